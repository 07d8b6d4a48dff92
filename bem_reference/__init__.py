"""Compact boundary-element core: 2D incompressible Kelvin kernels with Zener time marching
(numpy/scipy only; ``solver = "bem"`` in ``ridge run``).

Boundary integral equation (FORMULATION §4; Pozrikidis 1992, ch. 2, in its 2D form), at every marker
``x`` and time ``t``, with ``𝒢 = (G ⊛ d/dt)`` the Zener hereditary operator::

    𝒢[ c u + ∫_D T u dl ](x, t) = ∫_D U t dl          (U per unit modulus, T modulus-free)

Modules, in the order of the integral equation's terms:

- :mod:`.options` — the ``[bem]`` section (marker counts, smallest spacing, marching method);
- :mod:`.geometry` — the rectangle's straight constant elements, collocated at their midpoints
  (never at a corner), top graded exponentially from the contact point;
- :mod:`.kernels` — ``U``, ``T`` and their exact integrals over straight elements:
  :func:`~.kernels.single_layer` (log-singular self term analytic),
  :func:`~.kernels.double_layer` (principal value), :func:`~.kernels.free_term` (rigid body);
- :mod:`.system` — surface tension (flux-form discrete ``∂²/∂x²`` on the top), the element
  load, the elimination of the clamped-side tractions, the mirror-symmetric half system;
- :mod:`.marching` — static / ``0⁺`` / growth / decay by the shared Zener recursion
  (:mod:`ridge.zener`), or by the paper's history sum over all past steps;
- :mod:`.solver` — ``create(config, x, grid)`` and the cubic-spline profile at the requested x.

Measured (``scripts/bench_bem.py``): the paper's growth case at the paper's 700 markers is
within 5.3e−4 of the exact solution in ``u_y,max`` and 2.2e−4 in the slope at ``x = 1e−2``
at every step.
"""
