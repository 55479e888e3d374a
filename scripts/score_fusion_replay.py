#!/usr/bin/env python3
"""Scores a fusion replay (scripts/replay-fusion) against the sim truth in the source bag: each
camera's last time offset estimate (/diagnostics) against frame_truth (stamp - exposure, cameras
that send a timestamp), their mean error (the shared offset), and /localizer/pose against
/ground_truth/pose, over the run, after 25 s and per 5 s. replay_fusion.test reads the truth with
the same functions."""
import math
import sys

import numpy as np
import rosbag


def read_truth(bag_path):
    """(mean stamp - exposure in ms per camera that sends a timestamp, ground truth rows t, x, y)."""
    offsets_ms, ground = {}, []
    with rosbag.Bag(bag_path) as bag:
        for topic, msg, _ in bag.read_messages():
            if topic == "/ground_truth/pose":
                ground.append((msg.header.stamp.to_sec(), msg.pose.position.x, msg.pose.position.y))
            elif topic.endswith("/frame_truth") and not msg.dropped and msg.has_camera_stamp:
                offsets_ms.setdefault(msg.camera, []).append((msg.camera_stamp - msg.exposure).to_sec() * 1e3)
    return {c: float(np.mean(v)) for c, v in offsets_ms.items()}, np.array(ground).reshape(-1, 3)


def position_errors_m(fused, ground):
    """Horizontal error of each fused (t, x, y) against the ground truth interpolated at t."""
    fused = np.asarray(fused).reshape(-1, 3)
    return np.hypot(fused[:, 1] - np.interp(fused[:, 0], ground[:, 0], ground[:, 1]),
                    fused[:, 2] - np.interp(fused[:, 0], ground[:, 0], ground[:, 2]))


def rms_mm(errors_m, mask):
    return 1e3 * math.sqrt(float(np.mean(errors_m[mask] ** 2))) if mask.any() else float("nan")


def main(src, out):
    truth_ms, ground = read_truth(src)
    if not len(ground):
        sys.exit("score_fusion_replay: no /ground_truth/pose in %s (a sim bag is needed)" % src)
    offsets, fused = {}, []
    for topic, msg, _ in rosbag.Bag(out).read_messages():
        if topic == "/localizer/pose":
            p = msg.pose.pose.position
            fused.append((msg.header.stamp.to_sec(), p.x, p.y))
            continue
        for status in msg.status:
            for kv in status.values:
                if kv.key.endswith(" time_offset_ms"):
                    offsets[kv.key.split()[0]] = float(kv.value)
    if not fused:
        sys.exit("score_fusion_replay: the localizer published no pose (see the launch log)")
    fused = np.array(fused)
    errors = []
    for cam in sorted(offsets):
        if cam in truth_ms:
            errors.append(offsets[cam] - truth_ms[cam])
            print("%s: time offset %.1f ms, truth %.1f ms, error %+.1f ms" % (cam, offsets[cam], truth_ms[cam], errors[-1]))
        else:
            print("%s: time offset %.1f ms (receipt stamps: no truth)" % (cam, offsets[cam]))
    if errors:
        print("shared offset error (mean over the camera-stamped): %+.1f ms" % np.mean(errors))
    t, t0 = fused[:, 0], fused[0, 0]
    err = position_errors_m(fused, ground)
    print("fused RMS %.2f mm over %.0f s, %.2f mm after 25 s" % (rms_mm(err, t >= t0), t[-1] - t0, rms_mm(err, t >= t0 + 25)))
    print("per 5 s: " + " ".join("%.1f" % rms_mm(err, (t >= t0 + b) & (t < t0 + b + 5))
                                 for b in range(0, int(t[-1] - t0), 5)) + " mm")
    # The start-up (the yaw from the motion, the offsets held) in detail.
    print("first 5 s per 0.5 s: " + " ".join("%.1f" % rms_mm(err, (t >= t0 + 0.5 * b) & (t < t0 + 0.5 * b + 0.5))
                                              for b in range(10)) + " mm")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: score_fusion_replay.py SOURCE.bag REPLAY_OUT.bag")
    main(sys.argv[1], sys.argv[2])
