# randomize=robust and the band occluder (a bottle or pole in front of the object, cutting it in
# two), which the benchmark gained after robust was made.
defaults:
  - robust
  - _self_
families:
  band_occlusion: {probability: 0.3, severity: [1.0, 5.0]}
