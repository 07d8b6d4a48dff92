"""Compact boundary-element core: 2D incompressible Kelvin kernels with Zener time marching (numpy/scipy only)."""
