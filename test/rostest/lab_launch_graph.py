#!/usr/bin/env python3
"""Loads lab.launch, cameras.launch, replay.launch and sim_lab.launch through roslaunch's XmlLoader (the graph
roslaunch would start, nothing started) and checks it against the camera list given: one ingest
and one detector per camera in /<camera>/, on the machine its entry names (NAME@HOST) or the
central one, each camera host declared with its address, login and env-loader, and the same list,
in order, as ~cameras of every node that takes one."""
import os
import shlex
import subprocess
import sys
import tempfile
import unittest

import yaml

import roslaunch.config
import roslaunch.xmlloader
import rospkg
import rostest

PACKAGE_DIR = rospkg.RosPack().get_path("multicam_localization")
LAUNCH_DIR = os.path.join(PACKAGE_DIR, "launch")
LAB_LAUNCH_PY = os.path.join(PACKAGE_DIR, "scripts", "lab_launch.py")
# Six cameras: two on the central host, two on each of two camera hosts. A test has no second
# machine; the two hosts are two names of this one (roslaunch tells hosts apart by name).
SIX = "cam1 cam2 cam3@127.0.0.1 cam4@127.0.0.1 cam5@localhost cam6@localhost"
SIX_NAMES = ["cam1", "cam2", "cam3", "cam4", "cam5", "cam6"]
SIX_MACHINES = {"cam1": "central", "cam2": "central", "cam3": "127.0.0.1", "cam4": "127.0.0.1",
                "cam5": "localhost", "cam6": "localhost"}


def load(launch_file, *argv):
    config = roslaunch.config.ROSLaunchConfig()
    roslaunch.xmlloader.XmlLoader().load(os.path.join(LAUNCH_DIR, launch_file), config, argv=list(argv),
                                         verbose=False)
    return config


def camera_nodes(config):
    """{camera: {node type: machine name}} for the nodes in a /<camera>/ namespace."""
    cameras = {}
    for node in config.nodes:
        namespace = node.namespace.strip("/")
        if namespace.startswith("cam"):
            cameras.setdefault(namespace, {})[node.type] = node.machine_name
    return cameras


def camera_lists(config):
    return {name: p.value for name, p in config.params.items() if name.endswith("/cameras")}


class LabLaunchGraph(unittest.TestCase):
    def test_six_cameras_on_two_hosts(self):
        config = load("lab.launch", "camera_names:=" + SIX, "camera_host_user:=lab",
                      "camera_host_env_loader:=/opt/lab/env.sh")
        cameras = camera_nodes(config)
        self.assertEqual(sorted(cameras), SIX_NAMES)
        for camera, machine in SIX_MACHINES.items():
            self.assertEqual(cameras[camera], {"mjpeg_camera": machine, "blob_detector": machine}, camera)
        for host in ("127.0.0.1", "localhost"):
            machine = config.machines[host]
            self.assertEqual((machine.address, machine.user, machine.env_loader), (host, "lab", "/opt/lab/env.sh"))
        # Everything that is not a camera's runs on the central host.
        for node in config.nodes:
            if not node.namespace.strip("/").startswith("cam"):
                self.assertEqual(node.machine_name, "central", node.type)
        lists = camera_lists(config)
        for node in ("/extrinsic_calibrator", "/triangulator", "/localizer", "/camera_frusta"):
            self.assertEqual(lists.get(node + "/cameras"), SIX_NAMES, node)
        # cameras.yaml's blocks are loaded for the ingest nodes to read.
        self.assertEqual(config.params["/cam1/mjpeg_camera/camera_name"].value, "cam1")

    def test_camera_nodelets_share_one_manager_per_camera(self):
        config = load("lab.launch", "camera_names:=" + SIX, "camera_nodelets:=true")
        loads = {}
        for node in config.nodes:
            camera = node.namespace.strip("/")
            if camera.startswith("cam"):
                self.assertEqual((node.package, node.type), ("nodelet", "nodelet"), node.name)
                self.assertEqual(node.machine_name, SIX_MACHINES[camera], node.name)
                loads.setdefault(camera, {})[node.name] = node.args
        manager = "camera_manager"
        for camera in SIX_NAMES:
            self.assertEqual(loads[camera], {manager: "manager",
                                             "mjpeg_camera": "load multicam_localization/MjpegCamera " + manager,
                                             "blob_detector": "load multicam_localization/BlobDetector " + manager})
        # The nodelets read the same private parameters as the nodes.
        self.assertEqual(config.params["/cam1/mjpeg_camera/camera_name"].value, "cam1")
        self.assertTrue(config.params["/cam6/blob_detector/compressed"].value)

    def test_the_default_lab_is_four_cameras_on_one_host(self):
        config = load("lab.launch")
        cameras = camera_nodes(config)
        self.assertEqual(sorted(cameras), ["cam1", "cam2", "cam3", "cam4"])
        self.assertTrue(all(set(c.values()) == {"central"} for c in cameras.values()))
        self.assertEqual(sorted(config.machines), ["", "central"])

    def test_one_camera_host_for_all_cameras(self):
        # The older switch: camera_host moves every camera's ingest and detection there.
        config = load("lab.launch", "camera_host:=127.0.0.1", "camera_names:=cam1 cam2 cam3")
        cameras = camera_nodes(config)
        self.assertEqual(sorted(cameras), ["cam1", "cam2", "cam3"])
        self.assertTrue(all(set(c.values()) == {"camera_host"} for c in cameras.values()))
        self.assertEqual(config.machines["camera_host"].address, "127.0.0.1")

    def test_cameras_launch_starts_only_the_ingest(self):
        cameras = camera_nodes(load("cameras.launch", "camera_names:=" + SIX))
        self.assertEqual(sorted(cameras), SIX_NAMES)
        for camera, machine in SIX_MACHINES.items():
            self.assertEqual(cameras[camera], {"mjpeg_camera": machine}, camera)

    def test_replay_runs_a_detector_per_recorded_camera(self):
        config = load("replay.launch", "bag:=/nonexistent.bag", "camera_names:=" + " ".join(SIX_NAMES))
        cameras = camera_nodes(config)
        self.assertEqual(cameras, {camera: {"blob_detector": None} for camera in SIX_NAMES})
        for camera in SIX_NAMES:
            self.assertTrue(config.params["/%s/blob_detector/compressed" % camera].value)
        lists = camera_lists(config)
        self.assertEqual(lists["/triangulator/cameras"], SIX_NAMES)
        self.assertEqual(lists["/localizer/cameras"], SIX_NAMES)

    def test_the_simulated_lab_with_six_cameras(self):
        config = load("sim_lab.launch", "num_cameras:=6")
        cameras = camera_nodes(config)
        self.assertEqual(sorted(cameras), SIX_NAMES)
        for i, camera in enumerate(SIX_NAMES):
            self.assertEqual(set(cameras[camera]), {"mjpeg_camera", "blob_detector"}, camera)
            self.assertEqual(config.params["/%s/mjpeg_camera/url" % camera].value,
                             "http://127.0.0.1:%d/?action=stream" % (18181 + i))
            self.assertTrue(config.params["/%s/mjpeg_camera/camera_info_url" % camera].value.endswith(
                "/config/sim/%s.yaml" % camera))
        self.assertEqual(config.params["/sim_lab/num_cameras"].value, 6)
        lists = camera_lists(config)
        for node in ("/extrinsic_calibrator", "/triangulator", "/localizer", "/camera_frusta", "/demo_report"):
            self.assertEqual(lists.get(node + "/cameras"), SIX_NAMES, node)
        # Its own saved calibration: a 6-camera run leaves the 4-camera demo's file alone.
        self.assertTrue(config.params["/extrinsic_calibrator/extrinsics_file"].value.endswith(
            "multicam_localization_sim6_extrinsics.yaml"))
        self.assertTrue(load("sim_lab.launch").params["/extrinsic_calibrator/extrinsics_file"].value.endswith(
            "multicam_localization_sim_extrinsics.yaml"))

    def test_the_lab_appearance_gives_the_detectors_the_rolling_shutter(self):
        # The lab preset's cameras read out over 30 ms: every blob detector stamps rows with it;
        # the clean lab is global-shutter.
        for args, appearance, readout in (((), "clean", 0.0), (("appearance:=lab",), "lab", 0.03)):
            config = load("sim_lab.launch", *args)
            self.assertEqual(config.params["/sim_lab/appearance"].value, appearance)
            for camera in ("cam1", "cam2", "cam3", "cam4"):
                self.assertAlmostEqual(
                    float(config.params["/%s/blob_detector/rolling_shutter_readout_s" % camera].value), readout,
                    msg=camera)

    def test_the_lab_appearance_tracks_the_markers_class(self):
        # The lab preset switches a light: each blob detector's head class follows it through the
        # localizer's answers, which the localizer publishes (publish_accepted defaults on). The
        # clean lab and lab.launch keep fixed classes unless asked.
        for args, tracked in (((), ""), (("appearance:=lab",), "head"), (("track_class:=orange",), "orange")):
            config = load("sim_lab.launch", *args)
            for camera in ("cam1", "cam2", "cam3", "cam4"):
                self.assertEqual(config.params["/%s/blob_detector/track_class" % camera].value, tracked,
                                 msg="%s %s" % (camera, args))
        lab = load("lab.launch", "camera_names:=cam1 cam2", "track_class:=head")
        for camera in ("cam1", "cam2"):
            self.assertEqual(lab.params["/%s/blob_detector/track_class" % camera].value, "head")
        self.assertEqual(load("lab.launch", "camera_names:=cam1").params["/cam1/blob_detector/track_class"].value, "")

    def test_the_sims_marker_radius_comes_from_robot_yaml(self):
        # One description of the robot: the triangulator's and the localizer's sphere correction
        # take robot.yaml's marker_radius_m in the sim as in the lab (the sim renders that ball).
        with open(os.path.join(PACKAGE_DIR, "config", "robot.yaml")) as f:
            radius = yaml.safe_load(f)["marker_radius_m"]
        for launch in ("sim_lab.launch", "lab.launch"):
            config = load(launch)
            for node in ("triangulator", "localizer"):
                self.assertAlmostEqual(float(config.params["/%s/marker_radius_m" % node].value), radius,
                                       msg="%s %s" % (launch, node))

    def test_localization_as_nodelets_in_one_manager(self):
        config = load("localization.launch", "manager:=central", "start_manager:=true")
        nodes = {n.name: n for n in config.nodes}
        self.assertEqual((nodes["central"].package, nodes["central"].type, nodes["central"].args),
                         ("nodelet", "nodelet", "manager"))
        for name, plugin in (("wheel_odometry", "WheelOdometry"), ("localizer", "Localizer")):
            self.assertEqual((nodes[name].package, nodes[name].type), ("nodelet", "nodelet"), name)
            self.assertEqual(nodes[name].args, "load multicam_localization/%s central" % plugin)
        # Without a manager: the two executables, their parameters the same.
        plain = load("localization.launch")
        self.assertEqual({n.name: n.type for n in plain.nodes}, {"wheel_odometry": "wheel_odometry",
                                                                 "localizer": "localizer"})
        self.assertEqual({k: v.value for k, v in plain.params.items() if "/localizer/" in k or "/wheel_odometry/" in k},
                         {k: v.value for k, v in config.params.items() if "/localizer/" in k or "/wheel_odometry/" in k})

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()

    def tearDown(self):
        self.tmp.cleanup()

    def lab_launch_py(self, cameras_yaml):
        path = os.path.join(self.tmp.name, "cameras.yaml")
        with open(path, "w") as f:
            f.write(cameras_yaml)
        return subprocess.run([sys.executable, LAB_LAUNCH_PY, "--cameras", path, "--print", "camera_host_user:=lab"],
                              capture_output=True, text=True, timeout=30)

    def test_lab_launch_py_takes_the_cameras_and_hosts_from_the_yaml(self):
        blocks = []
        for camera, machine in SIX_MACHINES.items():
            host = "" if machine == "central" else "  host: %s\n" % machine
            blocks.append("%s:\n%s  mjpeg_camera:\n    url: http://192.168.1.1%s:8080/\n" % (camera, host, camera[-1]))
        run = self.lab_launch_py("".join(blocks))
        self.assertEqual(run.returncode, 0, run.stderr)
        command = shlex.split(run.stdout)
        self.assertEqual(command[:3], ["roslaunch", "multicam_localization", "lab.launch"])
        self.assertIn("camera_names:=" + SIX, command)
        config = load("lab.launch", *command[3:])
        cameras = camera_nodes(config)
        for camera, machine in SIX_MACHINES.items():
            self.assertEqual(cameras[camera], {"mjpeg_camera": machine, "blob_detector": machine}, camera)
            self.assertEqual(config.params["/%s/mjpeg_camera/url" % camera].value,
                             "http://192.168.1.1%s:8080/" % camera[-1])
        self.assertEqual(config.machines["127.0.0.1"].user, "lab")
        self.assertEqual(camera_lists(config)["/localizer/cameras"], SIX_NAMES)

    def test_lab_launch_py_names_what_is_wrong_with_the_yaml(self):
        run = self.lab_launch_py("cam1:\n  mjpeg_camera: {url: http://a/}\ncam2:\n  url: http://b/\n")
        self.assertEqual(run.returncode, 2)
        self.assertIn("camera 'cam2' has no mjpeg_camera block", run.stderr)
        self.assertEqual(run.stdout, "")
        run = self.lab_launch_py("")
        self.assertEqual(run.returncode, 2)
        self.assertIn("one block per camera", run.stderr)

    def test_lab_launch_py_on_the_shipped_cameras_yaml(self):
        run = subprocess.run([sys.executable, LAB_LAUNCH_PY, "--print"], capture_output=True, text=True, timeout=30)
        self.assertEqual(run.returncode, 0, run.stderr)
        self.assertIn("camera_names:=cam1 cam2 cam3 cam4", shlex.split(run.stdout))


if __name__ == "__main__":
    rostest.rosrun("multicam_localization", "lab_launch_graph", LabLaunchGraph)
