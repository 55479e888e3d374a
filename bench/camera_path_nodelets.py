#!/usr/bin/env python3
"""CPU of the camera path (mjpeg_camera -> blob_detector) as two nodes per camera against the same
two as nodelets in one manager per camera (sim_camera.launch nodelet:=true: the JPEG handed over
as a shared pointer instead of serialized over a socket), measured in the same run.

  bench/camera_path_nodelets.py [--cameras N] [--seconds S] [--fps F] [--raw]

By default the detector decodes the camera's JPEG itself (image_raw/compressed, half resolution:
the lab's setting), so what crosses between the two is ~20 kB a frame. --raw has mjpeg_camera
decode and the detector take image_raw (1280x720 bgr8, 2.7 MB a frame), where the copy counts.

`mcloc sim --serve` streams the simulated lab's cameras over HTTP on 127.0.0.1 (its own CPU is
not counted); for each mode a private roscore and one sim_camera.launch per camera run, and after
a warm-up the CPU time (utime + stime, /proc) of every process roslaunch started is taken over S
seconds, with the blobs each detector published in that time (so both modes did the same work).
Prints one line per mode and the ratio nodelets / nodes. Needs a built, sourced workspace.
"""
import argparse
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

CLOCK_TICKS = os.sysconf("SC_CLK_TCK")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def free_port_block(n):
    """n consecutive free ports (the sim serves camera i on base + i)."""
    for _ in range(50):
        base = free_port()
        try:
            socks = []
            for i in range(n):
                s = socket.socket()
                s.bind(("127.0.0.1", base + i))
                socks.append(s)
            for s in socks:
                s.close()
            return base
        except OSError:
            for s in socks:
                s.close()
    raise RuntimeError("no block of %d free ports" % n)


def descendants(pid):
    children = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open("/proc/%s/stat" % entry) as f:
                fields = f.read().rsplit(")", 1)[1].split()
            children.setdefault(int(fields[1]), []).append(int(entry))
        except (OSError, IndexError):
            continue
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        for c in children.get(p, []):
            out.append(c)
            todo.append(c)
    return out


def cpu_s(pids):
    total = 0.0
    for pid in pids:
        try:
            with open("/proc/%d/stat" % pid) as f:
                fields = f.read().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / CLOCK_TICKS
        except (OSError, IndexError):
            continue
    return total


def write_launch(path, cameras, base_port, nodelet, raw):
    with open(path, "w") as f:
        f.write("<launch>\n")
        for i in range(cameras):
            f.write('  <include file="$(find multicam_localization)/launch/sim_camera.launch">\n'
                    '    <arg name="camera" value="cam%d"/> <arg name="port" value="%d"/>\n'
                    '    <arg name="nodelet" value="%s"/> <arg name="half_resolution" value="%s"/>\n  </include>\n'
                    % (i + 1, base_port + i, str(nodelet).lower(), str(not raw).lower()))
        f.write("</launch>\n")


def count_blobs(env, cameras, seconds):
    """Blob messages per camera over `seconds`, counted by a rostopic subprocess (not measured)."""
    script = ("import rospy, sys, time\n"
              "from multicam_localization.msg import Observations\n"
              "rospy.init_node('bench_counter', anonymous=True, disable_signals=True)\n"
              "n = [0] * %d\n"
              "subs = [rospy.Subscriber('/cam%%d/blobs' %% (i + 1), Observations, "
              "(lambda i: lambda m: n.__setitem__(i, n[i] + 1))(i)) for i in range(%d)]\n"
              "time.sleep(%f)\n"
              "print(' '.join(str(x) for x in n))\n" % (cameras, cameras, seconds))
    return subprocess.Popen([sys.executable, "-c", script], env=env, stdout=subprocess.PIPE, text=True)


def run_mode(nodelet, args, base_port, workdir):
    env = dict(os.environ)
    env["ROS_MASTER_URI"] = "http://127.0.0.1:%d" % free_port()
    env["ROS_LOG_DIR"] = workdir
    master = subprocess.Popen(["roscore", "-p", env["ROS_MASTER_URI"].rsplit(":", 1)[1]], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    launch_file = os.path.join(workdir, "cameras_%s.launch" % ("nodelets" if nodelet else "nodes"))
    write_launch(launch_file, args.cameras, base_port, nodelet, args.raw)
    time.sleep(3.0)
    launch = subprocess.Popen(["roslaunch", launch_file], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        time.sleep(args.warmup)
        counter = count_blobs(env, args.cameras, args.seconds + 2.0)
        time.sleep(1.0)  # the counter's subscriptions connect
        pids = descendants(launch.pid)
        t0, c0 = time.monotonic(), cpu_s(pids)
        time.sleep(args.seconds)
        t1, c1 = time.monotonic(), cpu_s(pids)
        blobs = [int(x) for x in counter.communicate(timeout=60)[0].split()]
        return (c1 - c0) / (t1 - t0), sum(blobs) / (args.seconds + 2.0), len(pids)
    finally:
        for p in (launch, master):
            try:
                os.killpg(p.pid, signal.SIGINT)
                p.wait(timeout=20)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                os.killpg(p.pid, signal.SIGKILL)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cameras", type=int, default=4)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--warmup", type=float, default=8.0)
    parser.add_argument("--fps", type=float, default=10.0)
    parser.add_argument("--raw", action="store_true",
                        help="the detector on the decoded image_raw (bgr8, full resolution) instead of the JPEG")
    args = parser.parse_args()
    mcloc = shutil.which("mcloc") or os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".ws", "devel",
                                                   "lib", "multicam_localization", "mcloc")
    base_port = free_port_block(args.cameras)
    duration = 2 * (args.warmup + args.seconds + 15.0)
    sim = subprocess.Popen([mcloc, "sim", "--serve", "--port", str(base_port), "--cameras", str(args.cameras), "--fps",
                            str(args.fps), "--duration", str(duration)], stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL, start_new_session=True)
    workdir = tempfile.mkdtemp(prefix="bench_camera_path_")
    try:
        time.sleep(2.0)
        results = {}
        for nodelet in (False, True):
            results[nodelet] = run_mode(nodelet, args, base_port, workdir)
            name = "nodelets (one manager per camera)" if nodelet else "nodes (two processes per camera)"
            cores, rate, procs = results[nodelet]
            print("camera path (%s), %d cameras at %g fps, %-34s %.3f cores, %.1f blob messages/s (%d processes)"
                  % ("image_raw" if args.raw else "JPEG", args.cameras, args.fps, name + ":", cores, rate, procs))
        print("ratio nodelets / nodes: %.2f (CPU per blob message: %.2f)"
              % (results[True][0] / results[False][0],
                 (results[True][0] / max(results[True][1], 1e-9)) / (results[False][0] / max(results[False][1], 1e-9))))
    finally:
        os.killpg(sim.pid, signal.SIGINT)
        sim.wait(timeout=20)
        shutil.rmtree(workdir, ignore_errors=True)


if __name__ == "__main__":
    main()
