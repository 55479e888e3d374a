#!/usr/bin/env python3
"""Plays test/data/sim_demo_fusion_inputs.bag (a live make demo run: free-running cameras' blobs,
camera_info, wheel ticks, the calibrated rig) into replay_fusion.launch's wheel_odometry and
localizer, and checks them against the sim truth the bag carries: each camera-stamped time offset
(/diagnostics "<camera> time_offset_ms") against frame_truth's stamp - exposure, their mean error
(the offset all cameras share, which a start-up error used to push 50-105 ms off), and
/localizer/pose against /ground_truth/pose once the start-up is over."""
import bisect
import math
import subprocess
import sys
import time
import unittest

import rosbag
import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseWithCovarianceStamped


class ReplayFusion(unittest.TestCase):
    def test_offsets_and_track_match_the_truth(self):
        bag = rospy.get_param("~bag")
        offset_tolerance_ms = rospy.get_param("~offset_tolerance_ms", 15.0)
        shared_tolerance_ms = rospy.get_param("~shared_tolerance_ms", 12.0)
        rms_bound_m = rospy.get_param("~rms_after_25s_bound_m", 0.003)
        truth_ms, ground, topics = {}, [], ["/wheel_ticks", "/tf_static"]
        with rosbag.Bag(bag) as b:
            for topic, msg, _ in b.read_messages():
                if topic == "/ground_truth/pose":
                    ground.append((msg.header.stamp.to_sec(), msg.pose.position.x, msg.pose.position.y))
                elif topic.endswith("/frame_truth") and not msg.dropped and msg.has_camera_stamp:
                    truth_ms.setdefault(msg.camera, []).append((msg.camera_stamp - msg.exposure).to_sec() * 1e3)
                elif topic.endswith("/blobs") or topic.endswith("/camera_info"):
                    if topic not in topics:
                        topics.append(topic)
        self.assertGreater(len(truth_ms), 1, "the bag has no frame_truth of camera-stamped cameras: re-record it")
        self.assertTrue(ground, "the bag has no /ground_truth/pose")
        truth_ms = {c: sum(v) / len(v) for c, v in truth_ms.items()}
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
        rc = subprocess.call(["rosbag", "play", "--clock", "--quiet", bag, "--topics"] + topics)
        self.assertEqual(rc, 0, "rosbag play failed")
        time.sleep(3.0)  # the localizer's diagnostics run on wall time: one more round
        errors = {}
        for cam, true in sorted(truth_ms.items()):
            self.assertIn(cam, estimates, "no time_offset_ms of %s on /diagnostics" % cam)
            errors[cam] = estimates[cam] - true
        report = ", ".join("%s %.1f ms (truth %.1f)" % (c, estimates[c], truth_ms[c]) for c in sorted(errors))
        shared = sum(errors.values()) / len(errors)
        self.assertGreater(len(fused), 1000, "too few fused poses: %d" % len(fused))
        ground_t = [g[0] for g in ground]
        t0 = fused[0][0]
        squares = []
        for t, x, y in fused:
            if t < t0 + 25.0 or t > ground_t[-1]:
                continue
            i = max(1, min(len(ground) - 1, bisect.bisect_left(ground_t, t)))
            (ta, xa, ya), (tb, xb, yb) = ground[i - 1], ground[i]
            w = (t - ta) / (tb - ta) if tb > ta else 0.0
            squares.append((x - (xa + w * (xb - xa))) ** 2 + (y - (ya + w * (yb - ya))) ** 2)
        rms = math.sqrt(sum(squares) / len(squares))
        print("offsets: %s; shared error %+.1f ms; fused RMS after 25 s %.2f mm over %d poses" %
              (report, shared, rms * 1e3, len(squares)))
        for cam, err in errors.items():
            self.assertLess(abs(err), offset_tolerance_ms, "%s: %s" % (cam, report))
        self.assertLess(abs(shared), shared_tolerance_ms, report)
        self.assertLess(rms, rms_bound_m)


if __name__ == "__main__":
    rospy.init_node("replay_fusion")
    rostest.rosrun("multicam_localization", "replay_fusion", ReplayFusion, sys.argv)
