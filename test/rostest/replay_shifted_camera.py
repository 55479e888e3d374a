#!/usr/bin/env python3
"""Replays test/data/sim_replay_free_running.bag with one camera's stamps shifted (+40 ms by default: a camera
whose clock runs ahead) through replay.launch's detection and localizer, and checks that the
localizer's online estimate of that camera's time offset (stamp - exposure, /diagnostics
"<camera> time_offset_ms") moved by the shift relative to the other cameras, against the truth the
bag carries (sim_lab/<camera>/frame_truth: each frame's true exposure)."""
import os
import subprocess
import sys
import tempfile
import time
import unittest

import rosbag
import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray


def shift_bag(src, dst, camera, shift_s):
    """Copies src to dst with camera's image and camera_info stamps moved by shift_s; returns the
    true mean offset (stamp - exposure) per camera in dst."""
    shift = rospy.Duration.from_sec(shift_s)
    sent = {}  # camera -> {exposure: stamp in the original bag}
    stamps = {}  # (camera, stamp) seen on image topics
    with rosbag.Bag(src) as bag_in, rosbag.Bag(dst, "w") as bag_out:
        # Each connection's header goes along: /tf_static must stay latched, or rosbag play sends
        # the calibration before the nodes are connected and they never see a camera.
        for topic, msg, t, header in bag_in.read_messages(return_connection_header=True):
            parts = topic.strip("/").split("/")
            if topic.endswith("/frame_truth"):
                cam = msg.camera
                stamp = msg.camera_stamp if msg.has_camera_stamp else msg.arrival
                if not msg.dropped:
                    sent.setdefault(cam, []).append((stamp - msg.exposure).to_sec())
            elif parts[0] == camera and parts[-1] in ("compressed", "camera_info"):
                msg.header.stamp = msg.header.stamp + shift
            bag_out.write(topic, msg, t, connection_header=header)
    truth = {cam: sum(v) / len(v) for cam, v in sent.items() if v}
    if camera in truth:
        truth[camera] += shift_s
    return truth


class ReplayShiftedCamera(unittest.TestCase):
    def test_offset_estimate_finds_the_shift(self):
        bag = rospy.get_param("~bag")
        camera = rospy.get_param("~camera", "cam3")
        shift_s = rospy.get_param("~shift_s", 0.04)
        tolerance_ms = rospy.get_param("~tolerance_ms", 10.0)
        cameras = rospy.get_param("~cameras", ["cam1", "cam2", "cam3", "cam4"])
        tmp = tempfile.mkdtemp(prefix="mcl_shifted_")
        shifted = os.path.join(tmp, "shifted.bag")
        truth_s = shift_bag(bag, shifted, camera, shift_s)
        self.assertEqual(sorted(truth_s), sorted(cameras), "the bag has no frame_truth for every camera: re-record it")
        estimates = {}

        def on_diagnostics(msg):
            for status in msg.status:
                values = {kv.key: kv.value for kv in status.values}
                for c in cameras:
                    key = c + " time_offset_ms"
                    if key in values:
                        estimates[c] = (float(values[key]), float(values.get(c + " time_offset_std_ms", "nan")))

        rospy.Subscriber("/diagnostics", DiagnosticArray, on_diagnostics)
        # Wall time: under use_sim_time there is no clock until the bag plays. --delay: the nodes
        # connect to the player's topics before its first message (without it the run sometimes saw no
        # camera at all).
        time.sleep(3.0)  # the nodes subscribe; then the clock starts with the bag
        rc = subprocess.call(["rosbag", "play", "--clock", "--quiet", "--delay=2", shifted])
        self.assertEqual(rc, 0, "rosbag play failed")
        # The localizer publishes diagnostics on wall time: one more round after the last message.
        time.sleep(3.0)
        for c in cameras:
            self.assertIn(c, estimates, "no time_offset_ms of %s on /diagnostics" % c)
        others = [c for c in cameras if c != camera]
        # Relative to the other cameras: the common part is the odometry-vs-vision offset, which a
        # short bag at 0.16 m/s pins less well than the cameras' differences.
        est_rel = estimates[camera][0] - sum(estimates[c][0] for c in others) / len(others)
        true_rel = 1e3 * (truth_s[camera] - sum(truth_s[c] for c in others) / len(others))
        report = ", ".join("%s %.1f ms (sd %.1f, truth %.1f)" % (c, estimates[c][0], estimates[c][1], 1e3 * truth_s[c])
                           for c in cameras)
        print("shifted %s by %+.0f ms: %s; %s relative to the others %.1f ms, truth %.1f ms" %
              (camera, 1e3 * shift_s, report, camera, est_rel, true_rel))
        self.assertLess(abs(est_rel - true_rel), tolerance_ms, report)
        # And not merely moved: the shifted camera's estimate is the shift away from where it was.
        self.assertGreater(est_rel - (true_rel - 1e3 * shift_s), 0.5 * 1e3 * shift_s, report)


if __name__ == "__main__":
    rospy.init_node("replay_shifted_camera")
    rostest.rosrun("multicam_localization", "replay_shifted_camera", ReplayShiftedCamera, sys.argv)
