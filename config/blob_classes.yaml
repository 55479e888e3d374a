# Colour classes of blob_detector (rosparam-load into ~classes). OpenCV 8-bit HSV: hue 0..179
# (degrees / 2), saturation and value 0..255; hue_min > hue_max wraps through 0 (reds).
# Optional per class: circularity_min (t) and min_area_px2, else the node's ~circularity_min / ~min_area_px2.
# Tuned for the lab and sim_lab, checked against the sim's truth by test_sim_detection:
#  - orange reference points: printed discs on the floor, 2:1 to 3:1 ellipses seen from cameras 2 m
#    up (circularity 0.42-0.8, hence t 0.4). Brown or wooden objects (the sim's boxes: hue 15-21,
#    saturation 160, which JPEG q10's chroma blocks push to ~200, value <= 170) are kept out by
#    hue <= 20, saturation >= 180 and value >= 180 (the discs are bright: value >= 220), and by
#    area >= 40 px^2 (JPEG speckles of ~20 px^2).
#  - the robot's green head: a sphere, round from everywhere (the node's t 0.75).
classes:
  - {label: 0, class_name: orange, hue_min: 3, hue_max: 20, sat_min: 180, sat_max: 255, val_min: 180, val_max: 255, circularity_min: 0.4, min_area_px2: 40}
  - {label: 1, class_name: head, hue_min: 45, hue_max: 75, sat_min: 100, sat_max: 255, val_min: 40, val_max: 255}
