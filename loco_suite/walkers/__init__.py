"""Walkers: the Unitree A1 composer entity (`a1`), its ray grids' geometry (`ray_grid`, no
simulator) and their casts into MuJoCo (`heightmap`, `batch_scan`)."""
