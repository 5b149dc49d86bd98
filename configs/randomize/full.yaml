# randomize=band and the fixed scale (`scale_mode`: the grid a fixed 0.4-1 m across instead of
# fitted to the shape), so that every family of the robustness benchmark is drawn into the
# training and validation shapes.
defaults:
  - band
  - _self_
families:
  scale_mode: {probability: 0.25, severity: [1.0, 5.0]}
