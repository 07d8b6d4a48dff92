"""FEniCSx (dolfinx 0.5.2, 0.9, 0.11) finite-element solver of the visco-elastocapillary ridge.

:mod:`fem.options` (the ``[fem]`` section), :mod:`fem.solver` (``create(config, x, grid)``,
the :mod:`ridge.solvers` interface), :mod:`fem.sampling` (top-surface interpolation operator).
"""
