"""The scene pipeline on Open3D: from a scanned scene to classified parts and grasping points."""
