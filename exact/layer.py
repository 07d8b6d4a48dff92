"""Surface response of an incompressible layer on a rigid base, mode by mode (FORMULATION §5).

For a layer of thickness ``H = 1`` and shear modulus ``μ`` loaded by a normal surface traction
``σ̂(k)`` and no shear (transform ``û(k) = ∫ u e^{−ikx} dx``), the surface displacements are

    û_y = σ̂ K(k) / (2 μ k),       K(q) = (sinh 2q − 2q) / (cosh 2q + 2q² + 1)
    û_x = i R(k) û_y,             R(q) = 2q² / (sinh 2q − 2q)

(``K → 1``: half-space; ``K ≈ 2q³/3``: thin film). The derivation is the classical
Papkovich–Neuber/stream-function solution of plane incompressible elasticity in a strip; see
e.g. Style & Dufresne, Soft Matter 8, 7177 (2012), DOI 10.1039/C2SM25540E, for the same
kernel written for the compressible case, which reduces to this one at ν = 1/2.

With the solid surface tension the traction is ``σ̂ = f̂ − γs k² û_y`` (``γs = 1``). Writing the
surface stiffness ``c(k) = 2k/K(k)``, the Zener solid (modulus ``G + G1 e^{−t/τ}``) answers a
step of the load ``f̂`` with a single exponential per mode:

    û_y(k, t) = f̂ [A∞ + (A0 − A∞) e^{−λ t}],
    A0 = 1/(c (G+G1) + k²),   A∞ = 1/(c G + k²),
    λ  = (G1/η) (c G + k²) / (c (G+G1) + k²).

All functions are vectorised, evaluated without overflow for large ``q`` (through
``e^{−2q}``) and without cancellation for small ``q`` (through the series of ``sinh z − z``).
"""

from __future__ import annotations

import numpy as np

from ridge.parameters import Parameters
from ridge.zener import JUMP, zener_step

__all__ = ["sinh_minus_identity", "K", "R", "stiffness", "ModalResponse"]

_SERIES_TERMS = 12  # z < 1: Σ z^(2j+1)/(2j+1)!, j = 1…12, truncation < 1e-30


def sinh_minus_identity(z):
    """``sinh z − z`` for ``z ≥ 0`` without cancellation at small ``z``."""
    z = np.asarray(z, dtype=float)
    out = np.empty_like(z)
    small = z < 1.0
    zs = z[small]
    term = zs ** 3 / 6.0
    total = term.copy()
    for j in range(2, _SERIES_TERMS + 1):
        term = term * zs * zs / ((2 * j) * (2 * j + 1))
        total += term
    out[small] = total
    out[~small] = np.sinh(z[~small]) - z[~small]
    return out


def K(q):
    """Layer compliance factor ``(sinh 2q − 2q)/(cosh 2q + 2q² + 1)``, ``q = kH``."""
    z = 2.0 * np.abs(np.asarray(q, dtype=float))
    out = np.empty_like(z)
    small = z < 1.0
    zs = z[small]
    out[small] = sinh_minus_identity(zs) / (np.cosh(zs) + 0.5 * zs ** 2 + 1.0)
    zl = z[~small]
    e = np.exp(-zl)  # multiply through by 2 e^{−z}: no overflow at any q
    out[~small] = (1.0 - e * e - 2.0 * zl * e) / (1.0 + e * e + (zl ** 2 + 2.0) * e)
    return out


def R(q):
    """Ratio ``û_x / (i û_y) = 2q²/(sinh 2q − 2q)``: ``≈ 3/(2q)`` for small ``q``, ``→ 0`` large."""
    z = 2.0 * np.abs(np.asarray(q, dtype=float))
    out = np.empty_like(z)
    small = z < 1.0
    out[small] = 0.5 * z[small] ** 2 / sinh_minus_identity(z[small])
    zl = z[~small]
    e = np.exp(-zl)
    out[~small] = zl ** 2 * e / (1.0 - e * e - 2.0 * zl * e)
    return out


def stiffness(k):
    """``c(k) = 2k/K(k)``: normal surface traction per unit modulus and unit ``û_y``."""
    k = np.asarray(k, dtype=float)
    return 2.0 * k / K(k)


class ModalResponse:
    """``A0``, ``A∞``, ``λ`` and ``R`` at the wavenumbers ``k`` for the parameters ``p``."""

    def __init__(self, p: Parameters, k):
        self.p = p
        self.k = k = np.asarray(k, dtype=float)
        c = stiffness(k)
        tension = k * k  # γs k², γs = 1
        self.c = c
        self.A0 = 1.0 / (c * (p.G + p.G1) + tension)
        self.Ainf = 1.0 / (c * p.G + tension)
        self.rate = (p.G1 / p.eta) * (c * p.G + tension) / (c * (p.G + p.G1) + tension)
        self.R = R(k)

    def step_response(self, t):
        """``û_y / f̂`` after a unit step of the load at ``t = 0``: shape ``(len(k), len(t))``.

        ``t = 0`` is ``0⁺`` (``A0``); ``t = inf`` is the relaxed ``A∞``."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        with np.errstate(over="ignore"):
            decay = np.exp(-np.outer(self.rate, np.where(np.isinf(t), 0.0, t)))
        decay[:, np.isinf(t)] = 0.0
        return self.Ainf[:, None] + (self.A0 - self.Ainf)[:, None] * decay

    def recursion_response(self, grid, decay: bool = False, order: int = 2):
        """``û_y / f̂`` under the time-discrete Zener recursion on ``grid`` (:mod:`ridge.zener`).

        Each mode obeys the recursion the FEM and BEM apply to their fields,

            ĥ_{n+1} = e ĥ_n + G1 (b_new (û_{n+1} − û_n) + b_old (û_n − û_{n−1})),
            c (G û_{n+1} + ĥ_{n+1}) + k² û_{n+1} = f̂_{n+1},

        so its difference from :meth:`step_response` is the time-discretisation error alone.
        Growth starts from rest; decay (``decay=True``: load removed) from the relaxed state
        ``û = A∞``, ``ĥ = 0``. Returns shape ``(len(k), 1 + grid.n_steps)``.
        """
        p, c, k2 = self.p, self.c, self.k ** 2
        out = np.empty((len(self.k), 1 + grid.n_steps))
        force = 0.0 if decay else 1.0
        u_before = self.Ainf.copy() if decay else np.zeros_like(self.k)
        h = np.zeros_like(self.k)

        def advance(u, u_old, h, z):
            """Solve the step for û_{n+1}, then update ĥ."""
            hist = z.decay * h + p.G1 * (z.b_old * (u - u_old) - z.b_new * u)
            u_new = (force - c * hist) / (c * (p.G + p.G1 * z.b_new) + k2)
            return u_new, hist + p.G1 * z.b_new * u_new

        u, h = advance(u_before, u_before, h, JUMP)
        out[:, 0] = u
        u_old, dt_prev = u, None
        for step in grid.steps():
            z = zener_step(step.dt, p.tau, dt_prev, order)
            u_new, h = advance(u, u_old, h, z)
            u_old, u = u, u_new
            dt_prev = step.dt
            out[:, step.index] = u
        return out
