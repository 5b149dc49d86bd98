# @package _global_
# What a dataset is made of (shapes.dataset.DatasetSpec, less the seed); the thesis' by default:
# 3000/800/300 shapes in proportions 8:8:4:6, one partial view each.
defaults:
  - /proportions: thesis
  - /primitives: default
  - /scanner: kinect
  - /voxel: default
  - /randomize: "off"    # training-time randomization (configs/randomize/)

splits:
  train: 3000
  val: 800
  test: 300
# The negative families an `other` shape is drawn from (used only where proportions.other > 0):
# all but glued, sliced and shell (shapes.kinds.DEFAULT_NEGATIVES says why).
negatives: [torus, bowl, cup, l_bracket, t_bracket, wedge, pyramid, tetrahedron, blob, fragment,
            box_cylinder, sphere_pair, tray, tube, star_prism, dumbbell]
# Per class, negative families a share of its shapes is drawn from, labelled as the class (a
# labelling convention: {cylinder: {cup: 0.25}} counts open-topped pots and mugs as cylinders, as
# ../shared/real's labels do); a family drawn so is not one of the negatives. None by default.
variants: null
views: [1, 1]       # views merged per shape, drawn from this range (the thesis merges 4-7)
rim:                # floor left around the base, as a real segmentation leaves it
  probability: 0.5
  width: [0.003, 0.015]   # metres
