#!/usr/bin/env python3
"""Records a replayable bag of the simulated lab (what `make record-demo` and the replay test use).

Waits until the pipeline produces fixes (the extrinsic calibration at start-up has succeeded and is
on /tf_static), then runs `rosbag record` for ~duration_s of the topics replay.launch consumes
(*/image_raw/compressed, */camera_info, wheel_ticks, /tf_static) plus the sim's ground truth, and
shuts the launch down when the bag is closed.
"""
import os
import subprocess
import sys

import rospy
from geometry_msgs.msg import PoseWithCovarianceStamped


def main():
    rospy.init_node("record_demo")
    output = os.path.abspath(os.path.expanduser(rospy.get_param("~output", "demo.bag")))
    duration_s = float(rospy.get_param("~duration_s", 30.0))
    cameras = rospy.get_param("~cameras", ["cam1", "cam2", "cam3", "cam4"])
    topics = ["/wheel_ticks", "/tf_static", "/ground_truth/pose", "/ground_truth/marker"]
    for c in cameras:
        # frame_truth: each frame's true exposure, to score the replayed time offsets.
        topics += ["/%s/image_raw/compressed" % c, "/%s/camera_info" % c, "/sim_lab/%s/frame_truth" % c]
    rospy.loginfo("record_demo: waiting for the first fix on /pose (calibration at start-up)")
    try:
        rospy.wait_for_message("/pose", PoseWithCovarianceStamped, timeout=180.0)
    except rospy.ROSException:
        rospy.logfatal("record_demo: no fix on /pose within 180 s: calibration or detection failed, nothing recorded")
        sys.exit(1)
    os.makedirs(os.path.dirname(output), exist_ok=True)
    rospy.loginfo("record_demo: recording %.1f s to %s", duration_s, output)
    # rosbag writes <output>.active and renames it when closed: an interrupted run leaves no half bag
    # under the final name.
    rc = subprocess.call(["rosbag", "record", "--quiet", "--duration=%g" % duration_s, "-O", output] + topics)
    if rc != 0:
        rospy.logfatal("record_demo: rosbag record exited with %d", rc)
        sys.exit(1)
    rospy.loginfo("record_demo: wrote %s (%.1f MB); replay it with: roslaunch multicam_localization "
                  "replay.launch bag:=%s", output, os.path.getsize(output) / 1e6, output)
    rospy.signal_shutdown("recorded")


if __name__ == "__main__":
    main()
