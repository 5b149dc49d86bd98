# python -m pipeline input=PATH: scenes to objects, classes, primitives and grasping points.
# Lengths in metres; the defaults suit Kinect tabletop scenes at 0.6-2 m.
defaults:
  - override hydra/job_logging: disabled
  - _self_

input: null
checkpoint: default
merge: false          # a list of files is several views of one scene
voxel_size: 0.004     # downsampling before everything else
scene:                # pipeline.segmentation.SceneSpec
  normal_radius: 0.01 # DoN's small scale, also the normals' radius
  don_radius: 0.04    # DoN's large scale
  don_max: 0.1        # points at most this DoN are smooth
  tolerance: 0.01     # Euclidean clustering
  min_background: 100
  aligned: 0.8        # the thesis' background test: >= 80 % of normals aligned...
  aligned_deg: 15.0   # ...within this angle
  margin: 0.01        # objects start this far above the support plane
  min_object: 200
  max_object: null
  split: true         # cut clusters at concave creases (touching, stacked objects)...
  split_smoothness_deg: 10.0  # ...into smooth patches grown within this angle...
  split_curvature: 0.05       # ...from seeds flatter than this...
  concave_deg: 10.0           # ...joined unless concave beyond this angle
parts:                # pipeline.classify.PartSpec: region growing and the confidence loop
  normal_radius: 0.01
  neighbours: 30
  smoothness_deg: 8.0
  curvature: 0.05
  min_part: 50
  confidence: 0.7
  iterations: 3
  reduction: 0.2
gripper:              # pipeline.grasping.Gripper
  min_width: 0.005
  max_width: 0.15
  friction: 0.5

hydra:
  run:
    dir: outputs/pipeline/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
