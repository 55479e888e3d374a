# Colour classes of blob_detector (rosparam-load into ~classes). OpenCV 8-bit HSV: hue 0..179
# (degrees / 2), saturation and value 0..255; hue_min > hue_max wraps through 0 (reds).
# Tuned for the lab (and sim_lab): orange reference points, the robot's green head.
classes:
  - {label: 0, class_name: orange, hue_min: 3, hue_max: 22, sat_min: 120, sat_max: 255, val_min: 60, val_max: 255}
  - {label: 1, class_name: head, hue_min: 45, hue_max: 75, sat_min: 100, sat_max: 255, val_min: 40, val_max: 255}
