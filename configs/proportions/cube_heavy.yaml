# Skewed: mostly boxes, as the real tabletop scans are.
cube: 7
cylinder: 1
cone: 1
sphere: 1
