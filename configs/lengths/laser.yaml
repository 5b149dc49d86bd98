# @package _global_
# The thesis' setting: the G500's arm-mounted laser scanner over a pool floor covered in sand,
# 4-7 views merged, objects 15-60 cm (amphorae, boxes, pipes) at 1-3 m. Lengths are the Kinect
# preset's times 2.5; the floor's dunes ask for a wider alignment tolerance.
voxel_size: 0.01
scene:
  normal_radius: 0.025
  don_radius: 0.1
  tolerance: 0.025
  margin: 0.025
  min_height: 0.05
  occluded_gap: 0.375
  convex_gap: 0.1
  support_side: 0.75
  min_object: 200
  aligned_deg: 20.0   # sand ripples tilt the floor's normals more than a table's
parts:
  normal_radius: ${scene.normal_radius}  # region growing's normals: the scene's
