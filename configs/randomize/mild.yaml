# randomize=robust at half its probabilities: each family hits 15-20 % of the training and
# validation shapes (robust: 30-40 %), so about one shape in six stays clean and a randomized
# shape carries 1.6 of the benchmark's effects on average (robust: 3.2).
families:
  rim: {probability: 0.2, severity: [1.0, 5.0]}
  floor_patch: {probability: 0.15, severity: [1.0, 5.0]}
  tilted_remnant: {probability: 0.15, severity: [1.0, 5.0]}
  neighbour_fragment: {probability: 0.2, severity: [1.0, 5.0]}
  occlusion: {probability: 0.2, severity: [1.0, 5.0]}
  dropout: {probability: 0.15, severity: [1.0, 5.0]}
  density: {probability: 0.15, severity: [1.0, 5.0]}
  noise: {probability: 0.2, severity: [1.0, 5.0]}
  up_error: {probability: 0.2, severity: [1.0, 5.0]}
splits: [train, val]
noise_models: [quadratic, lateral]
