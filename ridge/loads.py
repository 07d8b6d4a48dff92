"""The contact-line load: a normalised Gaussian line force switched on or off at ``t = 0``.

FORMULATION §1 (Chan 2022, §2): ``f(x, t) = Γ(t) exp(−x²/m²) / (√π m)``, whose integral over
``x`` is ``Γ(t)``; ``m → 0`` gives ``Γ(t) δ(x)``. With ``û(k) = ∫ u e^{−ikx} dx`` its transform
is ``f̂(k, t) = Γ(t) exp(−k² m²/4)``.
"""

from __future__ import annotations

import math

import numpy as np

from .parameters import Case

__all__ = ["line_force", "gaussian", "gaussian_hat", "traction"]


def line_force(case: Case, gamma: float, t: float) -> float:
    """``Γ(t)``: ``γ`` for static, ``γ Θ(t)`` for growth, ``γ (1 − Θ(t))`` for decay.

    ``t = 0`` means ``0⁺`` (the instantaneous response after the switch), ``t < 0`` means
    before it; ``t = inf`` is the relaxed state.
    """
    case = Case(case)
    if case is Case.STATIC:
        return gamma
    on = t >= 0.0
    return gamma if (on == (case is Case.GROWTH)) else 0.0


def gaussian(x, m: float):
    """``exp(−x²/m²) / (√π m)``: unit integral, width ``m``."""
    x = np.asarray(x, dtype=float)
    return np.exp(-(x / m) ** 2) / (math.sqrt(math.pi) * m)


def gaussian_hat(k, m: float):
    """Fourier transform of :func:`gaussian`: ``exp(−k² m²/4)``."""
    k = np.asarray(k, dtype=float)
    return np.exp(-0.25 * (k * m) ** 2)


def traction(x, m: float, force: float):
    """Normal surface traction ``f(x) = Γ · gaussian(x, m)`` pulling the surface up."""
    return force * gaussian(x, m)
