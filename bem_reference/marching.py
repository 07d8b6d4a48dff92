"""Zener time marching of the reduced boundary equation ``𝒢[B u] + C u = F f̄`` (see
:mod:`bem_reference.system`).

``𝒢 w (t) = ∫_{−∞}^{t} G(t − s) dw/ds ds``, ``G(t) = G + G1 e^{−t/τ}``, i.e. ``𝒢 w = G w + q``
with the Maxwell-arm part ``q``. With ``w`` linear in time over each step (FORMULATION §3;
Simo & Hughes, *Computational Inelasticity*, 1998, §10.3)::

    q_{n+1} = e^{−Δt/τ} q_n + G1 β (w_{n+1} − w_n),      β = (τ/Δt)(1 − e^{−Δt/τ})

so each step solves ``[(G + G1 β) B + C] u_{n+1} = F f̄_{n+1} − e^{−Δt/τ} q_n + G1 β w_n``:
the matrix depends on ``Δt`` only — one LU per block of equal steps. The jump at ``0⁺`` is
``Δt → 0`` (``β = 1``, ``e^{−Δt/τ} = 0``): modulus ``G + G1``. Growth starts from rest
(``w = q = 0``); decay from the relaxed state under the load (``w = B u_static``, ``q = 0``).

``method = "history"`` (the paper's way, its eq. 10 in spirit) forms the same Maxwell-arm term
as a sum over **all** past steps instead of the recursion::

    e^{−Δt/τ} q_n = Σ_{k=0}^{n} G1 β_k e^{−(t_{n+1} − t_k)/τ} (w_k − w_{k−1})

(``k = 0`` the jump at ``0⁺`` with ``β_0 = 1``), cost ``O(n)`` per step and ``O(n²)`` in total,
memory ``O(n)``; it gives the recursion's answers to round-off.
"""

from __future__ import annotations

import math
import time
from typing import Iterator

import numpy as np
import scipy.linalg as sla

from ridge.loads import line_force
from ridge.parameters import Case, Parameters
from ridge.timegrid import TimeGrid

from .system import LayerSystem

__all__ = ["beta", "march"]


def beta(dt: float, tau: float) -> tuple[float, float]:
    """``(β, e^{−Δt/τ})`` of the exact-for-linear-strain recursion; ``dt = 0``: ``(1, 0)``."""
    if dt == 0.0:
        return 1.0, 0.0
    x = dt / tau
    return -math.expm1(-x) / x, math.exp(-x)


def march(system: LayerSystem, params: Parameters, case: Case, grid: TimeGrid | None,
          method: str = "recursion", stats: dict | None = None) -> Iterator[tuple[float, np.ndarray]]:
    """Yield ``(t, v)`` — the reduced top unknowns — for ``static`` ``(inf, v)``, otherwise
    ``(0.0, v(0⁺))`` and one per step of ``grid``. ``stats`` collects factorisation counts/times."""
    stats = {} if stats is None else stats
    stats.setdefault("factorisations", 0)
    stats.setdefault("t_factor", 0.0)
    stats.setdefault("t_solve", 0.0)
    stats.setdefault("t_history", 0.0)
    G, G1, tau, m = params.G, params.G1, params.tau, params.m
    case = Case(case)

    def factor(a, where):
        t0 = time.perf_counter()
        lu = system.factor(a, where)
        stats["factorisations"] += 1
        stats["t_factor"] += time.perf_counter() - t0
        return lu

    def solve(lu, rhs):
        t0 = time.perf_counter()
        v = sla.lu_solve(lu, rhs, check_finite=False)
        stats["t_solve"] += time.perf_counter() - t0
        return v

    if case is Case.STATIC:
        lu = factor(G, " (static, modulus G)")
        yield math.inf, solve(lu, system.load(m, params.gamma))
        return

    B = system.B
    if case is Case.GROWTH:
        w = np.zeros(system.n_unknowns)
    else:  # decay: relaxed under the load for t < 0
        lu = factor(G, " (relaxed state before the decay)")
        w = B @ solve(lu, system.load(m, params.gamma))
    q = np.zeros_like(w)

    # 0+: beta = 1, nothing decayed yet.
    lu = factor(G + G1, " (0+, modulus G + G1)")
    v = solve(lu, system.load(m, line_force(case, params.gamma, 0.0)) + G1 * w)
    w_new = B @ v
    dw0 = w_new - w
    q = G1 * dw0
    w = w_new
    yield 0.0, v
    if grid is None:
        return

    n_max = grid.n_steps + 1
    if method == "history":
        dW = np.empty((n_max, len(w)))
        dW[0] = dw0
        tk = np.empty(n_max)
        ck = np.empty(n_max)
        tk[0], ck[0] = 0.0, G1
    block, lu, b, e = -1, None, 1.0, 0.0
    loads: dict[float, np.ndarray] = {}
    for step in grid.steps():
        if step.block != block:
            block = step.block
            b, e = beta(step.dt, tau)
            lu = factor(G + G1 * b, f" (block {block}, dt = {step.dt:g})")
        force = line_force(case, params.gamma, step.t)
        if force not in loads:
            loads[force] = system.load(m, force)
        f = loads[force]
        if method == "history":
            t0 = time.perf_counter()
            n = step.index
            weights = ck[:n] * np.exp(-(step.t - tk[:n]) / tau)
            eq = weights @ dW[:n]
            stats["t_history"] += time.perf_counter() - t0
        else:
            eq = e * q
        v = solve(lu, f - eq + G1 * b * w)
        w_new = B @ v
        if method == "history":
            dW[step.index] = w_new - w
            tk[step.index], ck[step.index] = step.t, G1 * b
        else:
            q = eq + G1 * b * (w_new - w)
        w = w_new
        yield step.t, v
