#!/usr/bin/env python3
"""Exports image topics of a rosbag as image folders for `mcloc calibrate-rig` (rig calibration
from a recorded, waved board), each frame named by its header stamp in nanoseconds, so that
`--sync window:S` matches the cameras' frames by stamp:

  bag_to_frames.py demo.bag OUT cam1=/cam1/image_raw/compressed cam2=/cam2/image_raw ...
  mcloc calibrate-rig --target ... --source cam1=OUT/cam1 cam2=OUT/cam2 --sync window:0.02

sensor_msgs/CompressedImage JPEG/PNG bytes are written as they are; sensor_msgs/Image is
converted with cv_bridge and written as PNG. A message that cannot be converted is skipped and
counted. Prints one line per camera: frames written, skipped, first and last stamp.
"""
import os
import sys

import rosbag


def main(argv):
    if len(argv) < 4 or any('=' not in a for a in argv[3:]):
        sys.stderr.write(__doc__)
        return 2
    bag_path, out = argv[1], argv[2]
    topics = dict(a.split('=', 1)[::-1] for a in argv[3:])  # topic -> camera name
    counts = {name: [0, 0, None, None] for name in topics.values()}
    for name in topics.values():
        os.makedirs(os.path.join(out, name), exist_ok=True)
    bridge = None
    with rosbag.Bag(bag_path) as bag:
        missing = set(topics) - set(bag.get_type_and_topic_info().topics)
        if missing:
            sys.stderr.write('bag_to_frames: %s has no topic %s\n' % (bag_path, ', '.join(sorted(missing))))
            return 1
        for topic, msg, t in bag.read_messages(topics=list(topics)):
            name = topics[topic]
            c = counts[name]
            stamp = msg.header.stamp if msg.header.stamp.to_nsec() > 0 else t
            ns = stamp.to_nsec()
            try:
                if msg._type == 'sensor_msgs/CompressedImage':
                    ext = '.png' if 'png' in msg.format.lower() else '.jpg'
                    with open(os.path.join(out, name, '%019d%s' % (ns, ext)), 'wb') as f:
                        f.write(msg.data)
                else:
                    import cv2
                    from cv_bridge import CvBridge
                    bridge = bridge or CvBridge()
                    img = bridge.imgmsg_to_cv2(msg, 'bgr8')
                    cv2.imwrite(os.path.join(out, name, '%019d.png' % ns), img)
            except Exception as e:  # a malformed message: skipped and counted
                c[1] += 1
                sys.stderr.write('bag_to_frames: %s at %d: skipped: %s\n' % (topic, ns, e))
                continue
            c[0] += 1
            c[2] = ns if c[2] is None else min(c[2], ns)
            c[3] = ns if c[3] is None else max(c[3], ns)
    for name, (written, skipped, first, last) in sorted(counts.items()):
        print('%s: %d frames, %d skipped, stamps %.3f .. %.3f s' % (
            name, written, skipped, (first or 0) * 1e-9, (last or 0) * 1e-9))
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))
