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

**One contour for many times.** Talbot's contour scales with ``1/t``: a history of ``n`` times
costs ``n N/2`` evaluations of ``F``. Where ``F`` is dear (a layer's compliance from a 6×6
system per ``(k, s)``), :func:`hyperbola_nodes` gives one contour for every ``t`` in a window
``[t0, Λ t0]``: the hyperbola ``s(θ) = μ (1 + i sinh(θ + iφ))``, the midpoint rule in
``θ ∈ (0, A)`` with ``N`` nodes, its parameters those that balance the discretisation and
truncation errors over the window (Weideman & Trefethen, "Parabolic and hyperbolic contours
for computing the Bromwich integral", *Math. Comp.* 76, 1341 (2007),
DOI 10.1090/S0025-5718-07-01945-X, §4, with φ = 1.09):

    A = arccosh(((π − 2φ) Λ + 4φ − π)/((4φ − π) sin φ)),   μ = (4πφ − π²) N/(A t1),   h = A/N.

For ``Λ = 10`` and ``N = 32`` the error is 1.3e−14 … 3e−14 relative on ``e^{−t}``,
``(1 − e^{−10⁴ t})/10⁴`` and ``erfcx(3√t)`` over six decades (``tests/test_talbot.py``; a
window holding fewer times keeps the contour of ``[t1/Λ, t1]``): Talbot's 24 nodes' accuracy at 32
evaluations a *window* instead of 12 a *time* (:func:`window_nodes`: ``4/3`` of Talbot's
``N``). Its nodes reach ``arg s ≤ 149.6°`` (Talbot's 148°).
"""

from __future__ import annotations

import numpy as np

__all__ = ["talbot_nodes", "invert", "hyperbola_nodes", "windows", "window_nodes", "WINDOW"]

SIGMA, MU, ALPHA, NU = 0.6122, 0.5017, 0.6407, 0.2645
#: the hyperbola's angle φ and the ratio Λ of a window's last time to its first
PHI, WINDOW = 1.09, 10.0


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


def hyperbola_nodes(t, N: int = 32):
    """One contour for every time of ``t`` (``0 < min t``, ``max t ≤ WINDOW · min t``; the
    contour of the window ``[max t/WINDOW, max t]``): nodes
    ``s_j`` (shape ``(N,)``) and weights ``w`` (shape ``(len(t), N)``, ``e^{s_j t}``
    included) with ``f(t) ≈ Re Σ_j w_j F(s_j)`` for real ``f`` (module docstring)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if np.any(t <= 0) or not np.all(np.isfinite(t)):
        raise ValueError("hyperbola_nodes: t must be positive and finite")
    t1 = float(t.max())
    if t1 > WINDOW * (1.0 + 1e-12) * float(t.min()):
        raise ValueError(f"hyperbola_nodes: t spans {t1 / t.min():g} > {WINDOW:g}: split it "
                         "(windows)")
    # the window is [t1/Λ, t1] however few times it holds: a narrower one would push μ t1
    # up, and with it the round-off amplification e^{μ t1 (1 − sin φ)} (≈ 100 at Λ = 10,
    # 3e4 at Λ = 1: 3e-13 measured on e^{-t} with a one-time window)
    ratio = WINDOW
    A = np.arccosh(((np.pi - 2 * PHI) * ratio + 4 * PHI - np.pi) / ((4 * PHI - np.pi) * np.sin(PHI)))
    mu = (4 * np.pi * PHI - np.pi ** 2) * N / (A * t1)
    h = A / N
    theta = (np.arange(N) + 0.5) * h
    s = mu * (1.0 + 1j * np.sinh(theta + 1j * PHI))
    ds = 1j * mu * np.cosh(theta + 1j * PHI)
    # (1/2πi) ∫ e^{st} F ds over the whole contour = Im Σ … h/π over its upper half
    w = (h / np.pi) * (-1j) * ds[None, :] * np.exp(s[None, :] * t[:, None])
    return s, w


def window_nodes(talbot_nodes: int) -> int:
    """Nodes of a window's hyperbola for the accuracy of Talbot's ``talbot_nodes`` at one time
    (``⌈4N/3⌉``: 24 → 32, measured in ``tests/test_talbot.py``)."""
    return -(-4 * int(talbot_nodes) // 3)


def windows(t):
    """Index arrays splitting the positive times ``t`` (sorted or not) into windows of ratio
    at most :data:`WINDOW`, each from its smallest time."""
    t = np.asarray(t, dtype=float)
    order = np.argsort(t, kind="stable")
    out, i = [], 0
    while i < len(order):
        j = int(np.searchsorted(t[order], t[order[i]] * WINDOW, side="right"))
        out.append(order[i:j])
        i = j
    return out
