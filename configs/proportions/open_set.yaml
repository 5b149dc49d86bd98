# The thesis' 8:8:4:6 and as many shapes of negative families, labelled `other` (label 4).
cube: 8
cylinder: 8
cone: 4
sphere: 6
other: 6
