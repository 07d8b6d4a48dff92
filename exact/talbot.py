"""Numerical inverse Laplace transform on Weideman's optimised Talbot contour.

For ``F(s)`` analytic off the negative real axis (poles on it, or a branch cut along it),

    f(t) = (1/2πi) ∫_Γ e^{st} F(s) ds,     Γ: s(θ) = (N/t) [−σ + μ θ cot(αθ) + iνθ],  −π < θ < π,

with ``σ = 0.6122, μ = 0.5017, α = 0.6407, ν = 0.2645`` and the ``N``-point midpoint rule in
``θ``: error ``≈ e^{−1.358 N}`` in exact arithmetic, and round-off amplified only by
``max_Γ |e^{st}| = e^{0.171 N}`` (J. A. C. Weideman, "Optimizing Talbot's contours for the
inversion of the Laplace transform", *SIAM J. Numer. Anal.* 44, 2342 (2006),
DOI 10.1137/050625837; Trefethen, Weideman & Schmelzer, *BIT* 46, 653 (2006),
DOI 10.1007/s10543-006-0077-9). ``N = 24`` reaches ~1e−14 for the transforms of this project
(measured in ``tests/test_talbot.py`` against closed forms). The contour crosses the negative
axis at ``s = −1.35 N/t``; poles beyond it contribute ``e^{−1.35 N}`` at most.

A real ``f`` has ``F(s̄) = F̄(s)``: only the nodes with ``θ > 0`` are evaluated.
"""

from __future__ import annotations

import numpy as np

__all__ = ["talbot_nodes", "invert"]

SIGMA, MU, ALPHA, NU = 0.6122, 0.5017, 0.6407, 0.2645


def talbot_nodes(t, N: int = 24):
    """Nodes ``s_j`` (shape ``(len(t), N//2)``) and weights ``w_j`` with
    ``f(t) ≈ Re Σ_j w_j e^{s_j t} F(s_j)`` for real ``f``; ``t > 0``, ``N`` even."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if np.any(t <= 0) or not np.all(np.isfinite(t)):
        raise ValueError("talbot_nodes: t must be positive and finite")
    theta = -np.pi + (np.arange(N) + 0.5) * (2.0 * np.pi / N)
    theta = theta[theta > 0]
    a = ALPHA * theta
    cot = 1.0 / np.tan(a)
    z = -SIGMA + MU * theta * cot + 1j * NU * theta           # s t / N
    dz = MU * cot - MU * a / np.sin(a) ** 2 + 1j * NU          # d(s t/N)/dθ
    scale = N / t[:, None]
    s = scale * z[None, :]
    # (1/2πi) ∫ … s'(θ) dθ with the midpoint weight 2π/N, doubled for the conjugate half
    w = (2.0 / N) * scale * dz[None, :] / 1j * np.exp(N * z)[None, :]   # includes e^{s t}
    return s, w


def invert(F, t, N: int = 24):
    """``f(t)`` for the transform ``F`` (vectorised: ``F(s)`` with ``s`` of shape
    ``(n_t, N/2)`` returns that shape, or ``(..., n_t, N/2)`` for several transforms)."""
    s, w = talbot_nodes(t, N)
    return np.real(np.sum(w * F(s), axis=-1))
