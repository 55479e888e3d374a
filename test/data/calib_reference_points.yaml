# Six orange reference points on the floor, map coordinates in metres (used by the
# extrinsic_calibrator rostest).
points:
  - {id: 1, x: 0.0, y: 0.0, z: 0.0}
  - {id: 2, x: 3.0, y: 0.0, z: 0.0}
  - {id: 3, x: 0.5, y: 2.5, z: 0.0}
  - {id: 4, x: 2.8, y: 2.2, z: 0.0}
  - {id: 5, x: 1.5, y: 1.2, z: 0.0}
  - {id: 6, x: 0.4, y: 1.3, z: 0.0}
