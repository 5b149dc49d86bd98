# The shared voxelizer; see shapes.voxelize.VoxelSpec.
size: 30
scale: fit          # fit: the extent fills the grid | magnify: one voxel = 1/magnification units
magnification: 8.0
center: mass        # mass (Algorithm 4) | box
