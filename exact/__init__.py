"""Exact Fourier solution of the infinitely long Zener layer (FORMULATION §5)."""
