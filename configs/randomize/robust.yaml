# The benchmark's effects (shapes.corruptions) drawn into training and validation shapes, up to
# its severity 5, each family independently; half of the randomized shapes get the lateral noise.
families:
  rim: {probability: 0.4, severity: [1.0, 5.0]}
  floor_patch: {probability: 0.3, severity: [1.0, 5.0]}
  tilted_remnant: {probability: 0.3, severity: [1.0, 5.0]}
  neighbour_fragment: {probability: 0.4, severity: [1.0, 5.0]}
  occlusion: {probability: 0.4, severity: [1.0, 5.0]}
  dropout: {probability: 0.3, severity: [1.0, 5.0]}
  density: {probability: 0.3, severity: [1.0, 5.0]}
  noise: {probability: 0.4, severity: [1.0, 5.0]}
  up_error: {probability: 0.4, severity: [1.0, 5.0]}
splits: [train, val]
noise_models: [quadratic, lateral]
