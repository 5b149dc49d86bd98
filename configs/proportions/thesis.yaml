# Relative class weights (the thesis: every 8 cubes, 8 cylinders, 4 cones, 6 spheres).
cube: 8
cylinder: 8
cone: 4
sphere: 6
