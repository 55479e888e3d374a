#!/usr/bin/env python3
"""Records the simulated-lab demo and writes its report.

Subscribes to the ground truth of sim_lab and to every estimate of the pipeline (vision fixes of the
triangulator, the fused pose of the localizer, wheel odometry), shows progress while the demo runs,
and after `~duration_s` of sim time (or on shutdown) writes into `~output_dir`:
  track.csv      per truth sample: truth, latest vision fix, fused and odometry-only estimates
  track.png      top view (truth, vision fixes, fused, odometry-only) and error over time
  summary.json   fused_rms_m, vision_rms_m, odometry_rms_m, camera_center_errors_m, fix_rate_hz,
                 camera_time_offsets_ms (the localizer's estimates, from /diagnostics) and, in the sim,
                 camera_time_offset_errors_ms against the frames' true exposure (sim_lab/<camera>/frame_truth),
                 camera_observation_rates_hz, one_camera_stretch (fused error while only one camera sees), ...
and prints a summary table. Errors are horizontal (x, y) errors of base_link in map, each estimate
compared with the truth interpolated at the estimate's own stamp.
"""

import bisect
import csv
import json
import math
import os
import sys
import time

import rospy
import tf2_ros
from geometry_msgs.msg import PointStamped, PoseStamped, PoseWithCovarianceStamped
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry

try:
    from multicam_localization.msg import SimFrameTruth
except ImportError:  # a build without the sim's messages: no timing truth
    SimFrameTruth = None


class Track:
    """Time-stamped (t, x, y, z) samples, with linear interpolation."""

    def __init__(self):
        self.t, self.x, self.y, self.z = [], [], [], []

    def add(self, t, x, y, z=0.0):
        if self.t and t <= self.t[-1]:
            if t < self.t[-1] - 1.0:  # time went backwards (bag loop): start over
                self.__init__()
            else:
                return
        self.t.append(t)
        self.x.append(x)
        self.y.append(y)
        self.z.append(z)

    def __len__(self):
        return len(self.t)

    def at(self, t):
        if len(self.t) < 2 or t < self.t[0] or t > self.t[-1]:
            return None
        i = bisect.bisect_left(self.t, t)
        if i == 0:
            return self.x[0], self.y[0], self.z[0]
        t0, t1 = self.t[i - 1], self.t[i]
        a = 0.0 if t1 == t0 else (t - t0) / (t1 - t0)
        return (self.x[i - 1] + a * (self.x[i] - self.x[i - 1]), self.y[i - 1] + a * (self.y[i] - self.y[i - 1]),
                self.z[i - 1] + a * (self.z[i] - self.z[i - 1]))


def errors_against(truth, track, skip_before=None):
    out = []
    for t, x, y in zip(track.t, track.x, track.y):
        if skip_before is not None and t < skip_before:
            continue
        p = truth.at(t)
        if p is not None:
            out.append((t, math.hypot(x - p[0], y - p[1])))
    return out


def rms(values):
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else None


def proc_cpu_seconds():
    """CPU seconds (user + system) used so far by every process of this package."""
    total = 0.0
    tick = os.sysconf("SC_CLK_TCK")
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            with open("/proc/%s/cmdline" % pid, "rb") as f:
                cmd = f.read().decode(errors="replace")
            if "multicam_localization" not in cmd or "demo_report" in cmd:
                continue
            with open("/proc/%s/stat" % pid) as f:
                fields = f.read().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / tick
        except (OSError, IndexError, ValueError):
            continue
    return total


class DemoReport:
    def __init__(self):
        self.duration_s = float(rospy.get_param("~duration_s", 60.0))  # "1e9" arrives as a string
        self.output_dir = os.path.abspath(os.path.expanduser(rospy.get_param("~output_dir", "demo-report")))
        self.cameras = rospy.get_param("~cameras", ["cam1", "cam2", "cam3", "cam4"])
        self.map_frame = rospy.get_param("~map_frame", "map")
        self.truth_prefix = rospy.get_param("~truth_prefix", "truth/")
        self.warmup_s = rospy.get_param("~warmup_s", 0.0)
        self.progress_period_s = rospy.get_param("~progress_period_s", 5.0)
        self.truth, self.marker_truth = Track(), Track()
        self.vision, self.fused, self.odom_raw = Track(), Track(), Track()
        self.odom_yaw = []
        self.truth_yaw = []
        self.start = None
        self.cpu_start = proc_cpu_seconds()
        self.wall_start = time.time()
        self.tf_buffer = tf2_ros.Buffer(rospy.Duration(30.0))
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        rospy.Subscriber("ground_truth/pose", PoseStamped, self.on_truth, queue_size=100)
        rospy.Subscriber("ground_truth/marker", PointStamped, self.on_marker_truth, queue_size=100)
        rospy.Subscriber(rospy.get_param("~vision_topic", "pose"), PoseWithCovarianceStamped, self.on_vision,
                         queue_size=100)
        rospy.Subscriber(rospy.get_param("~fused_topic", "localizer/pose"), PoseWithCovarianceStamped, self.on_fused,
                         queue_size=100)
        rospy.Subscriber(rospy.get_param("~odom_topic", "odom"), Odometry, self.on_odom, queue_size=100)
        # Timing: the localizer's per-camera offsets (diagnostics) against the sim's frame truth.
        self.receipt_latency_s = float(rospy.get_param("~receipt_latency_s", 0.0))  # mjpeg_camera ~latency_s
        self.offset_settle_s = float(rospy.get_param("~offset_settle_s", 30.0))
        self.offset_estimates = {}   # camera -> (ms, std ms, accepted)
        self.offset_truth = {c: [] for c in self.cameras}  # (exposure, stamp - exposure)
        self.stretch = (rospy.get_param("~blind_all_but", ""), float(rospy.get_param("~blind_from_s", 0.0)),
                        float(rospy.get_param("~blind_until_s", 0.0)))
        rospy.Subscriber("/diagnostics", DiagnosticArray, self.on_diagnostics, queue_size=20)
        if SimFrameTruth is not None:
            for c in self.cameras:
                rospy.Subscriber("sim_lab/%s/frame_truth" % c, SimFrameTruth, self.on_frame_truth, callback_args=c,
                                 queue_size=100)
        self.written = False

    def on_diagnostics(self, msg):
        for status in msg.status:
            if "localizer" not in status.name:
                continue
            values = {kv.key: kv.value for kv in status.values}
            for c in self.cameras:
                if c + " time_offset_ms" in values:
                    try:
                        self.offset_estimates[c] = (float(values[c + " time_offset_ms"]),
                                                    float(values.get(c + " time_offset_std_ms", "nan")),
                                                    int(values.get(c + " observations_accepted", "0")))
                    except ValueError:
                        pass

    def on_frame_truth(self, msg, camera):
        if msg.dropped:
            return
        exposure = msg.exposure.to_sec()
        # The stamp mjpeg_camera gives the frame: the camera's X-Timestamp, else receipt - ~latency_s.
        stamp = msg.camera_stamp.to_sec() if msg.has_camera_stamp else msg.arrival.to_sec() - self.receipt_latency_s
        self.offset_truth[camera].append((exposure, stamp - exposure))

    def timing_summary(self, duration, e_fused):
        offsets, errors, rates = {}, {}, {}
        for c in self.cameras:
            est = self.offset_estimates.get(c)
            if est is None:
                continue
            offsets[c] = est[0]
            rates[c] = est[2] / duration
            settled = [d for t, d in self.offset_truth[c] if self.start is not None and t >= self.start + self.offset_settle_s]
            if settled:
                errors[c] = est[0] - 1000.0 * sum(settled) / len(settled)
        stretch = None
        camera, t0, t1 = self.stretch
        if camera and self.start is not None and t1 > t0:
            inside = [e for t, e in e_fused if self.start + t0 <= t <= self.start + t1]
            stretch = {"camera": camera, "from_s": t0, "until_s": t1, "fused_rms_m": rms(inside),
                       "fused_max_m": max(inside, default=None), "samples": len(inside)}
        return offsets, errors, rates, stretch

    @staticmethod
    def yaw_of(q):
        return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))

    def on_truth(self, msg):
        t = msg.header.stamp.to_sec()
        if self.start is None:
            self.start = t
        p = msg.pose.position
        self.truth.add(t, p.x, p.y, p.z)
        self.truth_yaw.append((t, self.yaw_of(msg.pose.orientation)))

    def on_marker_truth(self, msg):
        self.marker_truth.add(msg.header.stamp.to_sec(), msg.point.x, msg.point.y, msg.point.z)

    def on_vision(self, msg):
        p = msg.pose.pose.position
        self.vision.add(msg.header.stamp.to_sec(), p.x, p.y, p.z)

    def on_fused(self, msg):
        p = msg.pose.pose.position
        self.fused.add(msg.header.stamp.to_sec(), p.x, p.y, p.z)

    def on_odom(self, msg):
        p = msg.pose.pose.position
        self.odom_raw.add(msg.header.stamp.to_sec(), p.x, p.y, p.z)
        self.odom_yaw.append(self.yaw_of(msg.pose.pose.orientation))

    def odometry_in_map(self):
        """Odometry alone, anchored at the true start pose (what dead reckoning would give in map)."""
        track = Track()
        if not len(self.odom_raw) or not len(self.truth):
            return track
        t0 = self.odom_raw.t[0]
        start = self.truth.at(t0) or (self.truth.x[0], self.truth.y[0], 0.0)
        yaw_truth = min(self.truth_yaw, key=lambda ty: abs(ty[0] - t0))[1]
        dyaw = yaw_truth - self.odom_yaw[0]
        c, s = math.cos(dyaw), math.sin(dyaw)
        x0, y0 = self.odom_raw.x[0], self.odom_raw.y[0]
        for t, x, y in zip(self.odom_raw.t, self.odom_raw.x, self.odom_raw.y):
            dx, dy = x - x0, y - y0
            track.add(t, start[0] + c * dx - s * dy, start[1] + s * dx + c * dy)
        return track

    def camera_errors(self):
        errors, rotations = {}, {}
        for cam in self.cameras:
            frame = cam + "_optical"
            try:
                est = self.tf_buffer.lookup_transform(self.map_frame, frame, rospy.Time(0), rospy.Duration(0.5))
                tru = self.tf_buffer.lookup_transform(self.map_frame, self.truth_prefix + frame, rospy.Time(0),
                                                      rospy.Duration(0.5))
            except (tf2_ros.LookupException, tf2_ros.ExtrapolationException, tf2_ros.ConnectivityException,
                    tf2_ros.TimeoutException):
                errors[cam] = None
                rotations[cam] = None
                continue
            a, b = est.transform.translation, tru.transform.translation
            errors[cam] = math.sqrt((a.x - b.x) ** 2 + (a.y - b.y) ** 2 + (a.z - b.z) ** 2)
            qa, qb = est.transform.rotation, tru.transform.rotation
            dot = abs(qa.x * qb.x + qa.y * qb.y + qa.z * qb.z + qa.w * qb.w)
            rotations[cam] = math.degrees(2.0 * math.acos(min(1.0, dot)))
        return errors, rotations

    def elapsed(self):
        if self.start is None or not len(self.truth):
            return 0.0
        return self.truth.t[-1] - self.start

    def progress(self):
        fused = errors_against(self.truth, self.fused)
        rospy.loginfo("demo: %5.1f / %.0f s sim time | vision fixes %d | fused %d | odom %d | fused RMS so far %s",
                      self.elapsed(), self.duration_s, len(self.vision), len(self.fused), len(self.odom_raw),
                      "%.1f mm" % (1000 * rms([e for _, e in fused])) if fused else "-")

    def write(self):
        if self.written:
            return
        self.written = True
        os.makedirs(self.output_dir, exist_ok=True)
        skip = (self.start + self.warmup_s) if self.start is not None else None
        odometry = self.odometry_in_map()
        e_vision = errors_against(self.truth, self.vision, skip)
        e_fused = errors_against(self.truth, self.fused, skip)
        e_odom = errors_against(self.truth, odometry, skip)
        cam_err, cam_rot = self.camera_errors()
        duration = max(self.elapsed(), 1e-9)
        wall = time.time() - self.wall_start
        cpu = proc_cpu_seconds() - self.cpu_start
        offsets, offset_errors, obs_rates, stretch = self.timing_summary(duration, e_fused)
        summary = {
            "sim_time_s": round(self.elapsed(), 3),
            "fused_rms_m": rms([e for _, e in e_fused]),
            "fused_max_m": max((e for _, e in e_fused), default=None),
            "vision_rms_m": rms([e for _, e in e_vision]),
            "vision_max_m": max((e for _, e in e_vision), default=None),
            "odometry_rms_m": rms([e for _, e in e_odom]),
            "odometry_max_m": max((e for _, e in e_odom), default=None),
            "camera_center_errors_m": [cam_err[c] for c in self.cameras],
            "camera_rotation_errors_deg": [cam_rot[c] for c in self.cameras],
            "cameras": self.cameras,
            "fix_rate_hz": len(self.vision) / duration,
            "fused_rate_hz": len(self.fused) / duration,
            "odom_rate_hz": len(self.odom_raw) / duration,
            "vision_fixes": len(self.vision),
            "cpu_cores_used": cpu / wall if wall > 0 else None,
            "camera_time_offsets_ms": offsets,
            "camera_time_offset_errors_ms": offset_errors,
            "camera_observation_rates_hz": obs_rates,
            "one_camera_stretch": stretch,
            "errors_are": "horizontal (x, y) error in map vs sim truth at each estimate stamp (vision: the marker fix, directly above base_link; fused and odometry: base_link)",
        }
        with open(os.path.join(self.output_dir, "summary.json"), "w") as f:
            json.dump(summary, f, indent=2)
        self.write_csv(odometry)
        try:
            self.plot(odometry, e_vision, e_fused, e_odom)
        except Exception as e:  # the numbers matter more than the picture
            rospy.logwarn("demo: could not draw the plot: %s", e)
        print_summary(summary, self.output_dir)

    def write_csv(self, odometry):
        with open(os.path.join(self.output_dir, "track.csv"), "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t_s", "truth_x_m", "truth_y_m", "vision_x_m", "vision_y_m", "fused_x_m", "fused_y_m",
                        "odom_x_m", "odom_y_m"])
            for t, x, y in zip(self.truth.t, self.truth.x, self.truth.y):
                row = [round(t - self.start, 4), x, y]
                for track in (self.vision, self.fused, odometry):
                    p = track.at(t)
                    row += [p[0], p[1]] if p else ["", ""]
                w.writerow(row)

    def plot(self, odometry, e_vision, e_fused, e_odom):
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, (top, err) = plt.subplots(1, 2, figsize=(14, 6.5))
        top.plot(self.truth.x, self.truth.y, "k-", lw=2, label="truth")
        top.plot(self.vision.x, self.vision.y, ".", ms=2, color="tab:orange", label="vision fixes")
        top.plot(self.fused.x, self.fused.y, "-", lw=1, color="tab:blue", label="fused")
        top.plot(odometry.x, odometry.y, "--", lw=1, color="tab:green", label="odometry only")
        top.set_aspect("equal")
        top.set_xlabel("x [m] (map)")
        top.set_ylabel("y [m] (map)")
        top.set_title("Top view")
        top.legend(loc="best")
        for series, name, color in ((e_vision, "vision", "tab:orange"), (e_fused, "fused", "tab:blue"),
                                    (e_odom, "odometry only", "tab:green")):
            if series:
                err.plot([t - self.start for t, _ in series], [1000 * e for _, e in series], color=color, lw=1,
                         label=name)
        err.set_xlabel("t [s]")
        err.set_ylabel("horizontal error [mm]")
        err.set_yscale("log")
        err.set_title("Error against ground truth")
        err.legend(loc="best")
        fig.tight_layout()
        fig.savefig(os.path.join(self.output_dir, "track.png"), dpi=90)
        plt.close(fig)


def fmt_mm(v):
    return "-" if v is None else "%.1f mm" % (1000 * v)


def print_summary(s, output_dir):
    lines = [
        "",
        "=== multicam_localization demo: %.1f s of simulated lab ===" % s["sim_time_s"],
        "%-28s %12s %12s" % ("estimate", "RMS", "max"),
        "%-28s %12s %12s" % ("vision only (triangulator)", fmt_mm(s["vision_rms_m"]), fmt_mm(s["vision_max_m"])),
        "%-28s %12s %12s" % ("fused (localizer)", fmt_mm(s["fused_rms_m"]), fmt_mm(s["fused_max_m"])),
        "%-28s %12s %12s" % ("odometry only", fmt_mm(s["odometry_rms_m"]), fmt_mm(s["odometry_max_m"])),
        "camera calibration vs truth:",
    ]
    for cam, e, r in zip(s["cameras"], s["camera_center_errors_m"], s["camera_rotation_errors_deg"]):
        lines.append("  %-8s centre %10s   rotation %s" % (cam, fmt_mm(e), "-" if r is None else "%.3f deg" % r))
    if s.get("camera_time_offsets_ms"):
        lines.append("camera time offsets (stamp - exposure), estimated by the localizer:")
        for cam, v in sorted(s["camera_time_offsets_ms"].items()):
            err = s["camera_time_offset_errors_ms"].get(cam)
            lines.append("  %-8s %8.1f ms%s   %.1f observations/s" % (
                cam, v, "" if err is None else "   (error vs truth %+.1f ms)" % err,
                s["camera_observation_rates_hz"].get(cam, 0.0)))
    if s.get("one_camera_stretch"):
        st = s["one_camera_stretch"]
        lines.append("only %s sees the robot from %.0f to %.0f s: fused RMS %s, max %s" % (
            st["camera"], st["from_s"], st["until_s"], fmt_mm(st["fused_rms_m"]), fmt_mm(st["fused_max_m"])))
    lines += [
        "rates: vision fixes %.1f Hz, fused %.1f Hz, odometry %.1f Hz" % (s["fix_rate_hz"], s["fused_rate_hz"],
                                                                        s["odom_rate_hz"]),
        "CPU used by the pipeline: %s cores" % ("-" if s["cpu_cores_used"] is None else "%.2f" % s["cpu_cores_used"]),
        "report: %s/{summary.json,track.csv,track.png}" % output_dir,
        "",
    ]
    text = "\n".join(lines)
    print(text)
    sys.stdout.flush()
    with open(os.path.join(output_dir, "summary.txt"), "w") as f:
        f.write(text)


def main():
    rospy.init_node("demo_report")
    report = DemoReport()
    rospy.on_shutdown(report.write)
    rate = rospy.Rate(2.0)
    last_progress = -1e9
    while not rospy.is_shutdown():
        if report.start is not None and report.elapsed() >= report.duration_s:
            report.write()
            if rospy.get_param("~shutdown_when_done", True):
                rospy.signal_shutdown("demo finished")
            break
        if time.time() - last_progress >= report.progress_period_s:
            report.progress()
            last_progress = time.time()
        try:
            rate.sleep()
        except rospy.ROSTimeMovedBackwardsException:
            continue  # replay: the clock jumps when the bag starts or loops
        except rospy.ROSInterruptException:
            break


if __name__ == "__main__":
    main()
