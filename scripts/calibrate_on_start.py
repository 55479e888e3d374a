#!/usr/bin/env python3
"""Calls extrinsic_calibrator's ~calibrate once the cameras stream, retrying until it succeeds.

The demo (launch/sim_lab.launch) calibrates the cameras from the reference points at start-up; this
node does the call a person would make from a terminal, checks the answer (success, RMS under
~max_rms_px) and logs each camera's RMS and centre. It exits 0 on success, 1 when every attempt
failed (the launch then shows the calibrator's messages), 2 when the service does not appear within
~timeout_s.
"""

import sys

import rospy
from multicam_localization.srv import CalibrateExtrinsics, CalibrateExtrinsicsRequest


def main():
    rospy.init_node("calibrate_on_start")
    service = rospy.get_param("~service", "extrinsic_calibrator/calibrate")
    attempts = rospy.get_param("~attempts", 20)
    delay_s = rospy.get_param("~retry_delay_s", 1.0)
    max_rms_px = rospy.get_param("~max_rms_px", 2.0)
    timeout_s = rospy.get_param("~timeout_s", 60.0)
    service = rospy.resolve_name(service)
    rospy.loginfo("calibrate_on_start: waiting up to %.0f s for %s", timeout_s, service)
    try:
        rospy.wait_for_service(service, timeout=timeout_s)
    except rospy.ROSException:
        rospy.logerr("calibrate_on_start: the service %s did not appear within %.0f s: start the extrinsic_calibrator "
                     "(roslaunch multicam_localization lab.launch calibrate:=true; `rosservice list | grep calibrate` "
                     "shows where it runs) or pass _service:=<its ~calibrate>", service, timeout_s)
        return 2
    call = rospy.ServiceProxy(service, CalibrateExtrinsics)
    for attempt in range(1, attempts + 1):
        try:
            res = call(CalibrateExtrinsicsRequest())
        except rospy.ServiceException as e:
            rospy.logwarn("calibrate_on_start: attempt %d: call failed: %s", attempt, e)
            res = None
        if res is not None and res.success and res.rms_px <= max_rms_px:
            for name, rms, c in zip(res.camera_names, res.camera_rms_px, res.camera_centers):
                rospy.loginfo("calibrate_on_start: %s rms %.3f px, centre in map (%.4f, %.4f, %.4f) m", name, rms, c.x,
                              c.y, c.z)
            rospy.loginfo("calibrate_on_start: extrinsics done (rms %.3f px) after %d attempt(s)", res.rms_px, attempt)
            return 0
        if res is not None:
            rospy.logwarn("calibrate_on_start: attempt %d: %s (rms %.3f px)", attempt, res.message, res.rms_px)
        rospy.sleep(delay_s)
    rospy.logerr("calibrate_on_start: extrinsic calibration failed %d times; see extrinsic_calibrator's log", attempts)
    return 1


if __name__ == "__main__":
    sys.exit(main())
