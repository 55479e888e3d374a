# The six numbered orange reference points of the default simulated lab (mcl::sim::LabConfig::
# default_lab), map coordinates in metres: point 1 is the origin, x towards point 2, z up. In a
# real lab, measure them (or their distance matrix, see README) and write your own file.
points:
  - {id: 1, x: 0.0, y: 0.0, z: 0.0}
  - {id: 2, x: 1.6, y: 0.0, z: 0.0}
  - {id: 3, x: 1.75, y: 0.8, z: 0.0}
  - {id: 4, x: 1.3, y: 1.4, z: 0.0}
  - {id: 5, x: 0.25, y: 1.35, z: 0.0}
  - {id: 6, x: -0.15, y: 0.7, z: 0.0}
