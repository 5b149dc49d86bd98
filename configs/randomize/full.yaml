# randomize=robust and the two families the benchmark gained after it: the band occluder (a
# bottle or pole in front of the object, cutting it in two) and the fixed scale (`scale_mode`: the
# grid a fixed 0.4-1 m across instead of fitted to the shape), so that every family of the
# robustness benchmark is drawn into the training and validation shapes.
defaults:
  - robust
  - _self_
families:
  band_occlusion: {probability: 0.3, severity: [1.0, 5.0]}
  scale_mode: {probability: 0.25, severity: [1.0, 5.0]}
