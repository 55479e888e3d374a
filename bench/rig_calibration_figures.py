#!/usr/bin/env python3
"""Compares an `mcloc calibrate-rig --json` result with the simulator's truth.json.

usage: rig_calibration_figures.py RIG.json TRUTH.json

Prints, per camera: the error of T_ref_cam against the true relative pose (translation mm, rotation
deg), of T_map_cam against the true pose when the result is anchored, and the focal-length error.
Uses Debian's python3 with numpy only.
"""
import json
import sys

import numpy as np


def quat_to_R(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def T_of(j):
    T = np.eye(4)
    T[:3, :3] = quat_to_R(j["rotation_xyzw"])
    T[:3, 3] = j["translation"]
    return T


def angle_deg(R):
    return np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))


rig = json.load(open(sys.argv[1]))
truth = json.load(open(sys.argv[2]))
true_T = {c["name"]: np.array(c["T_map_camera"]["matrix"]).reshape(4, 4) for c in truth["cameras"]}
true_fx = {c["name"]: c["K"][0] for c in truth["cameras"]}
ref = rig["reference"]
worst = {"rel_mm": 0, "rel_deg": 0, "map_mm": 0, "map_deg": 0, "fx_pct": 0}
print("camera  views  rms_px  rel_err_mm  rel_err_deg  map_err_mm  map_err_deg  fx_err_%  sd_t_mm(x,y,z)")
for c in rig["cameras"]:
    if not c.get("solved", True):
        print(c["name"], "not solved:", c.get("error"))
        continue
    T_true_rel = np.linalg.inv(true_T[ref]) @ true_T[c["name"]]
    T_est = T_of(c["T_ref_cam"])
    rel_mm = 1e3 * np.linalg.norm(T_est[:3, 3] - T_true_rel[:3, 3])
    rel_deg = angle_deg(T_est[:3, :3].T @ T_true_rel[:3, :3])
    map_mm = map_deg = float("nan")
    if "T_map_cam" in c:
        T_map = T_of(c["T_map_cam"])
        map_mm = 1e3 * np.linalg.norm(T_map[:3, 3] - true_T[c["name"]][:3, 3])
        map_deg = angle_deg(T_map[:3, :3].T @ true_T[c["name"]][:3, :3])
        worst["map_mm"] = max(worst["map_mm"], map_mm)
        worst["map_deg"] = max(worst["map_deg"], map_deg)
    fx_pct = 100 * abs(c["camera_info"]["K"][0] / true_fx[c["name"]] - 1)
    worst["rel_mm"] = max(worst["rel_mm"], rel_mm)
    worst["rel_deg"] = max(worst["rel_deg"], rel_deg)
    worst["fx_pct"] = max(worst["fx_pct"], fx_pct)
    sd = ", ".join("%.3f" % (1e3 * v) for v in c["translation_sd_m"])
    print("%-6s  %5d  %6.3f  %10.3f  %11.4f  %10.3f  %11.4f  %8.3f  %s" % (
        c["name"], c["views"], c["rms_px"], rel_mm, rel_deg, map_mm, map_deg, fx_pct, sd))
print("worst: relative %.3f mm %.4f deg; in map %.3f mm %.4f deg; fx %.3f %%" % (
    worst["rel_mm"], worst["rel_deg"], worst["map_mm"], worst["map_deg"], worst["fx_pct"]))
