#!/usr/bin/env python3
"""Publishes each camera's viewing frustum as rviz markers (visualization_msgs/MarkerArray).

For every camera in ~cameras it listens to <camera>/camera_info and draws, in that camera's
optical frame (header.frame_id of the camera_info), the pyramid from the optical centre to the
image corners at ~depth_m, so rviz places it wherever tf (map -> <camera>_optical) says.
"""

import rospy
from geometry_msgs.msg import Point
from sensor_msgs.msg import CameraInfo
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray


def frustum_marker(info, index, depth_m):
    fx, fy, cx, cy = info.K[0], info.K[4], info.K[2], info.K[5]
    m = Marker()
    m.header.frame_id = info.header.frame_id
    m.ns = "camera_frusta"
    m.id = index
    m.type = Marker.LINE_LIST
    m.action = Marker.ADD
    m.pose.orientation.w = 1.0
    m.scale.x = 0.01
    m.color = ColorRGBA(0.2, 0.6, 1.0, 0.9)
    if fx <= 0 or fy <= 0:
        return None
    corners = []
    for u, v in ((0, 0), (info.width, 0), (info.width, info.height), (0, info.height)):
        corners.append(Point((u - cx) / fx * depth_m, (v - cy) / fy * depth_m, depth_m))
    origin = Point(0, 0, 0)
    for i, c in enumerate(corners):
        m.points += [origin, c, c, corners[(i + 1) % 4]]
    return m


def main():
    rospy.init_node("camera_frusta")
    cameras = rospy.get_param("~cameras", ["cam1", "cam2", "cam3", "cam4"])
    depth_m = rospy.get_param("~depth_m", 0.6)
    pub = rospy.Publisher("camera_frusta", MarkerArray, queue_size=1, latch=True)
    latest = {}

    def on_info(msg, index):
        latest[index] = msg

    for i, cam in enumerate(cameras):
        rospy.Subscriber(cam + "/camera_info", CameraInfo, on_info, callback_args=i, queue_size=1)
    rate = rospy.Rate(1.0)
    while not rospy.is_shutdown():
        markers = MarkerArray()
        for i, info in sorted(latest.items()):
            m = frustum_marker(info, i, depth_m)
            if m is not None:
                markers.markers.append(m)
        if markers.markers:
            pub.publish(markers)
        try:
            rate.sleep()
        except rospy.ROSInterruptException:
            break


if __name__ == "__main__":
    main()
