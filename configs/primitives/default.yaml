# Random primitives (metres, degrees); see shapes.primitives.PrimitiveSpec.
size: [0.05, 0.30]          # largest extent
box_aspect: [0.15, 1.0]     # each shorter side / longest side, log-uniform
cube_probability: 0.15      # a box that is an exact cube
cylinder_aspect: [0.3, 3.0] # height / diameter, log-uniform
cone_aspect: [0.4, 3.0]
attitude:                   # relative weights
  standing: 0.5
  lying: 0.3
  tipped: 0.2
tipped_deg: [10.0, 80.0]
