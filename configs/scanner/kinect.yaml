# A Kinect-like depth camera (metres, degrees); see shapes.scanner.ScannerSpec.
distance: [0.6, 2.0]
elevation: [15.0, 85.0]
pixel_pitch_mrad: 1.6
max_rays_across: 80
noise: true
noise_base: 0.0012
noise_quadratic: 0.0019
noise_model: quadratic    # quadratic | lateral (and jitter across the ray, as ToF/stereo)
noise_lateral_px: 0.7     # lateral: its sigma in pixels
dropout: 0.3
grazing_deg: 75.0
