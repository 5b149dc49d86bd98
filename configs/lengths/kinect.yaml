# @package _global_
# Depth camera (Kinect, Xtion) over a table at 0.6-2 m: 1-4 mm between points, 1-3 mm depth
# noise, objects 5-30 cm. The mOSD scans in ../shared/real were tuned on.
voxel_size: 0.004     # downsampling: about the point spacing at 1.5 m
scene:
  normal_radius: 0.01 # DoN's small scale, also the normals' radius: ~2.5 x voxel_size
  don_radius: 0.04    # DoN's large scale: ~the smallest object's half size
  tolerance: 0.01     # Euclidean clustering: bridges a missing pixel, not a gap between objects
  margin: 0.01        # objects start this far above the support plane (its noise and bumps)
  min_height: 0.02    # a cluster whose top is lower above the plane is a sliver of the table
  occluded_gap: 0.15  # pieces this far apart, their gap hidden behind an occluder, are one object
  convex_gap: 0.04    # pieces this far apart that fold outward into each other are one object
  support_side: 0.3   # a plane narrower than this that carries nothing is a box's face (no_support)
  min_object: 50      # points: a 3 cm object's visible faces at 4 mm (min_height rules out slivers)
parts:
  normal_radius: ${scene.normal_radius}  # region growing's normals: the scene's
