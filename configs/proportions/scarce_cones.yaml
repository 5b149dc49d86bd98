# Skewed: cones ten times rarer than the other classes (does the net still learn them?).
cube: 10
cylinder: 10
cone: 1
sphere: 10
