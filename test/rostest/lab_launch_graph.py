#!/usr/bin/env python3
"""Loads lab.launch, cameras.launch, replay.launch and sim_lab.launch through roslaunch's XmlLoader (the graph
roslaunch would start, nothing started) and checks it against the camera list given: one ingest
and one detector per camera in /<camera>/, on the machine its entry names (NAME@HOST) or the
central one, each camera host declared with its address, login and env-loader, and the same list,
in order, as ~cameras of every node that takes one."""
import os
import unittest

import roslaunch.config
import roslaunch.xmlloader
import rospkg
import rostest

LAUNCH_DIR = os.path.join(rospkg.RosPack().get_path("multicam_localization"), "launch")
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


if __name__ == "__main__":
    rostest.rosrun("multicam_localization", "lab_launch_graph", LabLaunchGraph)
