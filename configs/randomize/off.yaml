# Training-time randomization (shapes.randomize.RandomizeSpec): off, the dataclass default.
# A family listed with probability > 0 hits a sample with that probability, at a severity drawn
# uniformly from its range (1..5, the benchmark's severities, interpolated between).
families:
  rim: {probability: 0.0, severity: [1.0, 5.0]}
  floor_patch: {probability: 0.0, severity: [1.0, 5.0]}
  tilted_remnant: {probability: 0.0, severity: [1.0, 5.0]}
  neighbour_fragment: {probability: 0.0, severity: [1.0, 5.0]}
  occlusion: {probability: 0.0, severity: [1.0, 5.0]}
  band_occlusion: {probability: 0.0, severity: [1.0, 5.0]}
  dropout: {probability: 0.0, severity: [1.0, 5.0]}
  density: {probability: 0.0, severity: [1.0, 5.0]}
  noise: {probability: 0.0, severity: [1.0, 5.0]}
  up_error: {probability: 0.0, severity: [1.0, 5.0]}
  scale_mode: {probability: 0.0, severity: [1.0, 5.0]}
splits: [train, val]    # the test split stays clean
noise_models: []        # scanner noise models a randomized sample draws from; []: the scanner's
