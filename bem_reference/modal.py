"""``[time] method = "modal"`` for the BEM: a reduced basis in the modulus, then closed-form modes.

The BEM's reduced boundary equation (:mod:`ridge.bem.system`) at modulus ``a`` is
``(a B + C) u = F f̄`` — the pencil ``μ K + S`` of :mod:`ridge.time.modal` with ``K = B``, ``S = C``.
It is dense and small (``LayerSystem.n_unknowns``, 799 on the paper's layout), collocation, not
symmetric. Its modes are found in a small space first (:func:`reduced_modes`), as the FEM's are
(:mod:`ridge.fem.modal`), for the same reason: a full eigen-decomposition of the ``n × n``
pencil costs ``~25 n³`` flops, 0.15 s on the paper's layout at ``Λ = 0`` and 0.36 s with a
Shuttleworth surface (the ``u_x`` columns of ``C`` are no longer zero, so LAPACK's balancing no
longer isolates half the matrix), where a rational Krylov basis of three or four poles, each
one LU (``⅔ n³``) and ``DEPTH`` back-substitutions, costs 0.07–0.11 s and reproduces the direct
solves better (measured on the paper's layout: 1e−12 against the full decomposition's
1e−11 at ``Λ = 0, 5`` and 2.7e−8 at ``Λ = 1e6``, where the full decomposition missed the
``[time] modal_rtol`` check and the run stepped).

1. **Snapshots (rational Krylov).** At each pole ``μ_f`` one LU of ``μ_f B + C`` and the
   Arnoldi-orthogonalised moments ``v_{k+1} = (μ_f B + C)⁻¹ B q_k``, ``DEPTH`` at a time (Ruhe,
   *Linear Algebra Appl.* 58, 391 (1984), DOI 10.1016/0024-3795(84)90221-0), each
   orthogonalised twice against the basis (CGS2); a moment whose new part is below ``DROP``
   of its norm is not kept but its successor is tried, two in a row end the pole. The first
   poles are ``G0`` and ``G∞``.
2. **Galerkin projection** ``K_r = QᵀBQ``, ``S_r = QᵀCQ``, ``f_r = QᵀF f̄`` (``Q`` orthonormal),
   decomposed in full (:func:`ridge.time.modal.decompose`; ``r ≪ n``): ``right = Q V_r``.
3. **Where it is checked, and where the basis grows.** The relative residual
   ``‖(μB + C) Q y(μ) − F f̄‖/‖F f̄‖`` of the reduced solution ``y(μ)`` at the candidates
   between the poles on ``[G∞, G0]`` (:func:`ridge.time.modal.greedy_candidates`) *and on the
   frequency curve* ``μ(iω)`` of the material's arms, ``ω`` from ``0.01/τ_max`` to
   ``100/τ_min`` (:func:`frequency_candidates`). The real interval alone is not enough: a
   basis of depth 6 met 6.5e−12 there while its history was 1.2e−8 off and its residual on
   ``μ(iω)`` 1.3e−7 (measured, paper's layout): the step response reads the resolvent off the
   real axis, where a new real pole's solution is mostly in the space already and what is
   missing are higher moments. So the next pole goes to ``|μ|`` of the worst candidate (the
   same pole again: its next moments), and when that adds nothing, the live pole nearest it
   deepens. Done when every residual is below ``RESIDUAL_FACTOR × [time] modal_rtol``, or
   below ``[time] modal_rtol`` once it stalls (round-off: at ``Λ = 1e6`` a floor of 1e−10
   to 4e−10); after ``MAX_POLES`` poles or ``MAX_BASIS`` vectors, every mode of the pencil.

Checked before it is used (the reduced modes, and the full ones if those fail): every mode
relaxes, the modal sums are real, and the modal solution at ``μ = G0`` (the ``0⁺`` state), ``G∞`` (static) and their geometric mean has a
relative residual ``‖(μB + C)u − F f̄‖ / ‖F f̄‖`` below ``[time] modal_rtol``, and equals the
direct LU solve there to the same tolerance. Otherwise the run steps (the recursion of
:mod:`ridge.bem.marching`) and ``solver_info.time_method`` says why. Only the ``LayerSystem``
interface is used (``B``, ``C``, ``load``, ``factor``), and the marker layout, the interpolation
and the checks are those of :class:`ridge.bem.solver.BemSolver`.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Iterator

import numpy as np
import scipy.linalg as sla

from ridge.time.modal import ModalHistory, Modes, decompose, greedy_candidates, real_part
from ridge.problem.observables import Profile
from ridge.problem.parameters import Case
from ridge.problem.schema import ConfigError
from ridge.runner.solvers import SolverError

from .solver import BemSolver

__all__ = ["create", "refusal", "BemModal", "reduced_modes"]

#: moments per pole (a pole's LU costs ~n/3 back-substitutions; depth 16 took the paper's layout
#: to 3 poles, depth 6 to 5 and a 1e−8 history error the real-axis check did not see)
DEPTH = 16
#: a moment whose part new to the basis is below this fraction of its norm ends its pole
DROP = 1e-12
#: candidates per decade of ``μ`` between poles, and per decade of ``ω`` on ``μ(iω)``
PER_DECADE = 3.0
FREQUENCIES_PER_DECADE = 6.0
#: the residual the greedy loop stops at, as a fraction of ``[time] modal_rtol`` (the checks
#: against the direct solves then pass with a margin of ten)
RESIDUAL_FACTOR = 0.1
#: poles, or basis vectors, before the loop gives up and decomposes the whole pencil
MAX_POLES = 12
MAX_BASIS = 200


def frequency_candidates(material) -> np.ndarray:
    """``μ(iω)`` of the material's arms, ``ω`` log-spaced from ``0.01/τ_max`` to ``100/τ_min``
    (``FREQUENCIES_PER_DECADE``): the moduli the step response reads off the real axis."""
    taus = [a.tau for a in material.arms]
    lo, hi = math.log10(0.01 / max(taus)), math.log10(100.0 / min(taus))
    om = np.logspace(lo, hi, max(2, int(math.ceil((hi - lo) * FREQUENCIES_PER_DECADE)) + 1))
    return material.mu_arms(1j * om)


def reduced_modes(B: np.ndarray, C: np.ndarray, f: np.ndarray, material, rtol: float):
    """The modes of ``μB + C`` in a rational Krylov space built for the load ``f`` (module
    docstring): ``(Modes, info)``, or ``(None, info)`` when ``MAX_POLES`` did not reach the
    residual ``RESIDUAL_FACTOR · rtol`` (``info["reason"]``)."""
    n = len(f)
    nf = float(np.linalg.norm(f))
    cols: list[np.ndarray] = []
    poles: list[float] = []

    def orthogonalise(v):
        norm = float(np.linalg.norm(v))
        if cols:
            Q = np.column_stack(cols)
            for _ in range(2):   # CGS2
                v = v - Q @ (Q.T @ v)
        return v, float(np.linalg.norm(v)) / norm if norm > 0 else 0.0

    live: dict[float, list] = {}   # pole -> [its LU, its next moment] while it has more

    def add_pole(mu: float) -> int:
        """The pole's solution and its next ``DEPTH`` moments (a pole met again continues
        its moments); how many were new to the basis. A moment already in the basis is not
        kept but its successor is tried (the solution at a new pole is often in the space
        of the others, its higher moments not); two in a row end the pole."""
        if mu not in live:
            lu = sla.lu_factor(mu * B + C, check_finite=False)
            live[mu] = [lu, sla.lu_solve(lu, f, check_finite=False)]
            poles.append(float(mu))
        lu, v = live[mu]
        added = dropped = 0
        for _ in range(DEPTH):
            w, kept = orthogonalise(v)
            if kept > DROP and len(cols) < n:
                q = w / np.linalg.norm(w)
                cols.append(q)
                added, dropped = added + 1, 0
            else:
                q, dropped = v / np.linalg.norm(v), dropped + 1
                if dropped == 2 or len(cols) >= n:
                    del live[mu]   # the pole's space is exhausted
                    return added
            v = sla.lu_solve(lu, B @ q, check_finite=False)
        live[mu][1] = v
        return added

    freq = frequency_candidates(material)
    add_pole(material.G0)
    add_pole(material.G_inf)
    saturated, previous = False, math.inf
    while True:
        Q = np.column_stack(cols)
        BQ, CQ = B @ Q, C @ Q
        Kr, Sr, fr = Q.T @ BQ, Q.T @ CQ, Q.T @ f
        cand = np.concatenate([greedy_candidates(poles, PER_DECADE), freq])
        res = np.empty(len(cand))
        for i, mu in enumerate(cand):
            y = np.linalg.solve(mu * Kr + Sr, fr)
            res[i] = np.linalg.norm(mu * (BQ @ y) + CQ @ y - f) / nf
        worst = int(np.argmax(res))
        info = {"basis": "reduced", "poles": poles, "size": len(cols),
                "max_candidate_residual": float(res[worst])}
        # done at the target, or at rtol once the residual stalls (the last pole brought
        # nothing new to DROP, or did not halve the residual): what is left is round-off
        # (measured: up to 10x the direct solve's own residual where the error was 1e-11;
        # at Λ = 1e6 a floor of 1.5e-10 to 4e-10, where chasing it crowded 12 poles at G∞)
        stalled = saturated or res[worst] > 0.5 * previous
        previous = float(res[worst])
        if res[worst] <= RESIDUAL_FACTOR * rtol or (stalled and res[worst] <= rtol):
            m = decompose(Kr, Sr)
            return Modes(m.kappa, m.sigma, Q @ m.right, m.left @ Q.T), info
        if saturated or len(poles) >= MAX_POLES or len(cols) >= min(n, MAX_BASIS):
            info["reason"] = (f"{len(poles)} poles, basis {len(cols)}: residual "
                              f"{res[worst]:.2g} > [time] modal_rtol = {rtol:g}")
            return None, info
        # the next pole at |μ| of the worst candidate (a pole met again: its further moments);
        # when that brings nothing new, the further moments of the live pole nearest it
        pole = float(abs(cand[worst]))
        near = min(poles, key=lambda q: abs(math.log(pole / q)))
        if abs(pole / near - 1.0) < 1e-6:
            pole = near
        added = add_pole(pole) if pole in live or pole not in poles else 0
        for other in sorted(live, key=lambda q: abs(math.log(pole / q))):
            if added:
                break
            added = add_pole(other)
        saturated = added == 0


def refusal(config) -> str | None:
    """Why this module cannot carry ``config`` (one line), or ``None``: the marching variants
    of ``[bem] method`` other than the recursion are stepping schemes
    (``ridge.runner.solvers.time_method`` asks before ``"auto"`` picks modal)."""
    method = config.section("bem").method
    if method != "recursion":
        return (f"[bem] method = {method!r}: a time-stepping variant; with [time] method = "
                "\"modal\" there are no steps (leave it at \"recursion\")")
    return None


class BemModal:
    """The BEM solver's set-up, its history from the modes of ``(B, C)``."""

    def __init__(self, config, x, grid, fields_dir: Path | None = None):
        reason = refusal(config)
        if reason:
            raise ConfigError(reason)
        self.base = BemSolver(config, x, grid, fields_dir)
        self.config, self.grid = config, grid
        self.info = self.base.info
        self.info["time_method"] = {"method": "modal", "requested": config.time.method}
        self.history = None
        if Case(config.case) is Case.STATIC:
            self.info["time_method"]["note"] = ("static: the modal solution is the direct solve "
                                                "at G_inf")
        else:
            self._setup()

    def _setup(self):
        cfg, system = self.config, self.base.system
        mat = cfg.material
        tm = self.info["time_method"]
        t0 = time.perf_counter()
        self.history = None
        rtol = cfg.time.modal_rtol
        f1 = system.load_vector(self.base.load)  # the whole load the top feels (γ, jumps)
        modes, basis = reduced_modes(system.B, system.C, f1, mat, rtol)
        tm["basis"] = basis
        hist, checks, reason = self._try(modes, f1, rtol)
        if reason is not None:   # every mode of the pencil (the reduced basis failed: why)
            if modes is not None:
                basis["failed"] = reason
            basis["basis"] = "full"
            try:
                hist, checks, reason = self._try(decompose(system.B, system.C), f1, rtol)
            except np.linalg.LinAlgError as exc:
                hist, checks, reason = None, {}, str(exc)
        tm.update(modes=int(len(hist.modes.sigma)) if hist is not None else None,
                  unknowns=int(system.n_unknowns), complex_modes=bool(hist is not None
                                                                   and not hist.modes.real),
                  t_decompose_s=time.perf_counter() - t0, **checks)
        if reason is not None:
            tm.update(method="step", fallback=reason)
            self.info.setdefault("warnings", []).append(
                f"[time] method = \"modal\" fell back to stepping: {reason}")
            self.state = self.base.state   # stepping checkpoints as it always does
            return
        self.history = hist

    def _try(self, modes: Modes | None, f1: np.ndarray, rtol: float):
        """``(history, checks, reason)``: the modes' history and :meth:`_check`'s verdict
        (``reason`` ``None`` when it passed)."""
        if modes is None:
            return None, {}, "the reduced basis did not converge"
        try:
            hist = ModalHistory(self.config.material, modes, modes.left @ f1, 1.0)
            checks = self._check(hist, f1)
        except np.linalg.LinAlgError as exc:
            return None, {}, str(exc)
        reason = checks.get("failed")
        if reason is None and not checks["max_rel_residual"] <= rtol:
            reason = (f"relative residual {checks['max_rel_residual']:.2g} > [time] modal_rtol "
                      f"= {rtol:g}")
        if reason is None and not checks["max_rel_diff_direct"] <= rtol:
            reason = (f"differs from the direct solve by {checks['max_rel_diff_direct']:.2g} > "
                      f"[time] modal_rtol = {rtol:g}")
        return hist, checks, reason

    def _check(self, hist: ModalHistory, f1: np.ndarray) -> dict:
        """Residual and direct-solve difference of the modal solution at ``G0``, ``√(G∞ G0)``
        and ``G∞``; stability of every mode."""
        system, mat = self.base.system, self.config.material
        if not hist.stable():
            return {"failed": "a mode does not relax (a root of κ μ(s) + σ with Re s ≥ 0)"}
        res, diff = [], []
        for mu in (mat.G0, math.sqrt(mat.G0 * mat.G_inf), mat.G_inf):
            u = real_part(hist.modes.right @ ((hist.modes.left @ f1)
                                               / (mu * hist.modes.kappa + hist.modes.sigma)),
                          "modal solve")
            r = (mu * system.B + system.C) @ u - f1
            res.append(float(np.linalg.norm(r) / np.linalg.norm(f1)))
            direct = sla.lu_solve(system.factor(mu), f1, check_finite=False)
            diff.append(float(np.abs(u - direct).max() / np.abs(direct).max()))
        return {"max_rel_residual": max(res), "max_rel_diff_direct": max(diff),
                "checked_moduli": [mat.G0, math.sqrt(mat.G0 * mat.G_inf), mat.G_inf]}

    def run(self, start: dict | None = None) -> Iterator[tuple[float, Profile]]:
        """The profiles at the grid's times (``0⁺`` first) or the static ``(inf, profile)``."""
        if self.history is None:  # static, or fell back: the stepping solver
            yield from self.base.run(start)
            return
        t_run = time.perf_counter()
        case = Case(self.config.case)
        times = np.array([math.inf]) if case is Case.STATIC else self.grid.times
        modes = self.history.modes
        chunk = 256
        for lo in range(0, len(times), chunk):
            tt = times[lo: lo + chunk]
            try:
                v = real_part(modes.right @ self.history.coefficients(case, tt), "modal history")
            except np.linalg.LinAlgError as exc:
                raise SolverError(str(exc), lo, float(tt[0])) from None
            for k, t in enumerate(tt):
                prof = self.base.interp.from_unknowns(v[:, k])
                if not prof.finite():
                    raise SolverError("non-finite displacements", lo + k, float(t))
                self.info["t_run_s"] = time.perf_counter() - t_run
                yield float(t), prof


def create(config, x, grid, fields_dir: Path | None = None) -> BemModal:
    """The modal-time BEM solver for ``config`` (the driver picks it: ``ridge.runner.solvers``)."""
    return BemModal(config, x, grid, fields_dir)
