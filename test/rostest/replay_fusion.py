#!/usr/bin/env python3
"""Plays test/data/sim_demo_fusion_inputs.bag (a live make demo run: free-running cameras' blobs,
camera_info, wheel ticks, the calibrated rig) into replay_fusion.launch's wheel_odometry and
localizer, and checks them against the sim truth the bag carries: each camera-stamped time offset
(/diagnostics "<camera> time_offset_ms") against frame_truth's stamp - exposure, their mean error
(the offset all cameras share, which a start-up error used to push 50-105 ms off), and
/localizer/pose against /ground_truth/pose once the start-up is over."""
import os
import subprocess
import sys
import time
import unittest

import numpy as np
import rosbag
import rospkg
import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseWithCovarianceStamped

# The truth and the error the way scripts/replay-fusion scores a replay.
sys.path.insert(0, os.path.join(rospkg.RosPack().get_path("multicam_localization"), "scripts"))
from score_fusion_replay import position_errors_m, read_truth  # noqa: E402


class ReplayFusion(unittest.TestCase):
    def test_offsets_and_track_match_the_truth(self):
        bag = rospy.get_param("~bag")
        offset_tolerance_ms = rospy.get_param("~offset_tolerance_ms", 15.0)
        shared_tolerance_ms = rospy.get_param("~shared_tolerance_ms", 12.0)
        rms_bound_m = rospy.get_param("~rms_after_25s_bound_m", 0.003)
        # The nodes run on the bag's clock and stamps, so a faster replay feeds them the same data.
        rate = rospy.get_param("~rate", 1.0)
        truth_ms, ground = read_truth(bag)
        topics = ["/wheel_ticks", "/tf_static"]
        with rosbag.Bag(bag) as b:
            topics += sorted(t for t in b.get_type_and_topic_info().topics
                             if t.endswith("/blobs") or t.endswith("/camera_info"))
        self.assertGreater(len(truth_ms), 1, "the bag has no frame_truth of camera-stamped cameras: re-record it")
        self.assertTrue(len(ground), "the bag has no /ground_truth/pose")
        estimates, fused = {}, []

        def on_diagnostics(msg):
            for status in msg.status:
                for kv in status.values:
                    if kv.key.endswith(" time_offset_ms"):
                        estimates[kv.key.split()[0]] = float(kv.value)

        def on_pose(msg):
            fused.append((msg.header.stamp.to_sec(), msg.pose.pose.position.x, msg.pose.pose.position.y))

        rospy.Subscriber("/diagnostics", DiagnosticArray, on_diagnostics)
        rospy.Subscriber("/localizer/pose", PoseWithCovarianceStamped, on_pose)
        time.sleep(3.0)  # wall time: the nodes subscribe; the clock starts with the bag
        rc = subprocess.call(["rosbag", "play", "--clock", "--quiet", "--rate=%g" % rate, bag, "--topics"] + topics)
        self.assertEqual(rc, 0, "rosbag play failed")
        time.sleep(3.0)  # the localizer's diagnostics run on wall time: one more round
        errors = {}
        for cam, true in sorted(truth_ms.items()):
            self.assertIn(cam, estimates, "no time_offset_ms of %s on /diagnostics" % cam)
            errors[cam] = estimates[cam] - true
        report = ", ".join("%s %.1f ms (truth %.1f)" % (c, estimates[c], truth_ms[c]) for c in sorted(errors))
        shared = sum(errors.values()) / len(errors)
        self.assertGreater(len(fused), 1000, "too few fused poses: %d" % len(fused))
        fused = np.array(fused)
        scored = (fused[:, 0] >= fused[0, 0] + 25.0) & (fused[:, 0] <= ground[-1, 0])
        errors_m = position_errors_m(fused[scored], ground)
        rms = float(np.sqrt(np.mean(errors_m ** 2)))
        print("offsets: %s; shared error %+.1f ms; fused RMS after 25 s %.2f mm over %d poses" %
              (report, shared, rms * 1e3, len(errors_m)))
        for cam, err in errors.items():
            self.assertLess(abs(err), offset_tolerance_ms, "%s: %s" % (cam, report))
        self.assertLess(abs(shared), shared_tolerance_ms, report)
        self.assertLess(rms, rms_bound_m)


if __name__ == "__main__":
    rospy.init_node("replay_fusion")
    rostest.rosrun("multicam_localization", "replay_fusion", ReplayFusion, sys.argv)
