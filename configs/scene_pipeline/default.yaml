# @package _global_
# The scene pipeline's parameters (pipeline.scene.PipelineSpec), shared by pipeline.yaml and
# evaluate.yaml. Lengths, in metres, come from the preset of the scans' length scale
# (lengths/*.yaml), which sets them: lengths=kinect (tabletop depth camera, the default) or
# lengths=laser. Every value here and there equals the dataclass default it configures (a test
# checks it), so the code and the configs cannot drift apart.
defaults:
  - _self_
  - /lengths: kinect

units: m              # the cloud files' length unit: m, cm or mm (scaled to metres on reading)
scale_to_spacing: true  # a cloud sparser than the voxel grid leaves a dense scan (a far or
                        # low-resolution sensor, a cloud stored on a 1 cm grid) is segmented,
                        # split and checked over neighbourhoods grown to match (up to 4x)

scene:                # pipeline.segmentation.SceneSpec (and lengths/*.yaml)
  don_max: 0.1        # points at most this DoN are smooth (|DoN| lies in 0..1)
  min_background: 100 # points: the smallest support surface
  aligned: 0.8        # the thesis' background test: >= 80 % of normals aligned...
  aligned_deg: 15.0   # ...within this angle
  max_object: null    # points; null: no limit
  split: true         # cut clusters at concave creases (touching, stacked objects)...
  split_smoothness_deg: 10.0  # ...into smooth patches grown within this angle...
  split_curvature: 0.05       # ...from seeds flatter than this...
  concave_deg: 10.0           # ...joined unless concave beyond this angle;
  min_piece: 200              # points: smaller pieces stay with their neighbour
  hidden: 0.75        # pieces whose gap is this much hidden behind an occluder are one object
  convex: 0.6         # pieces whose nearest point pairs this much fold outward are one object
  min_density: 0.33   # a point with fewer others within normal_radius than this share of the
                      # cloud's median count is a sensor artefact (mixed pixels, speckle)
  frame: auto        # the cloud's: camera (optical), z_up (a world frame) or auto (camera where
                     # a camera at its viewpoint can have seen its points)
  no_support: cutout # a cloud with no support surface: an object cut out of its scene, "up"
                     # from its frame, or refuse
  camera_pitch_deg: 45.0  # camera frame, no support: "up" is the optical frame's -y tilted toward
                          # the sensor by how far a tabletop robot's camera looks down
parts:                # pipeline.classify.PartSpec: region growing and the confidence loop
  neighbours: 30      # PCL's number of neighbours...
  smoothness_deg: 8.0 # ...whose normals within this angle join a part...
  curvature: 0.05     # ...and grow it further when flatter than this
  min_part: 50        # points: smaller parts are left out
  confidence: 0.7     # the thesis' threshold on the top probability
  iterations: 3       # whole object, then up to 2 splits with...
  reduction: 0.2      # ...curvature and neighbours reduced by 20 % each time; then `unknown`
gripper:              # pipeline.grasping.Gripper
  min_width: 0.005    # jaw opening range
  max_width: 0.15
  friction: 0.5       # contact friction coefficient: the friction cone's half-angle is atan(0.5)
  pad_size: 0.02      # side of the square finger pads
  finger_length: 0.1  # how far the fingers reach below the palm
  finger_thickness: 0.01
  palm_thickness: 0.02  # the palm spans the whole opening
grasp_checks:         # pipeline.grasp_checks.ScanCheckSpec: a grasp against the scan
  surface_tolerance: 0.006  # a pad's points lie this near its patch (4 mm voxels, Kinect noise)...
  min_pad_points: 4   # ...at least this many per pad
  approach_distance: 0.1  # the gripper starts this far back along its approach...
  open_margin: 0.02   # ...its fingers open this much wider than the grasp...
  max_intruders: 3    # ...and meet at most this many of the scene's other points...
  occluded_depth: 0.05  # ...or of the space this far behind another object's, hidden from view
