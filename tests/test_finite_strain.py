"""The finite-strain FEM (``[fem] kinematics = "finite"``, :mod:`ridge.fem.finite_strain`).

Each test asserts a number that could be wrong: the linear FEM as the small-load limit (with the
observed order 1 of the difference), Newton's observed quadratic order, the area identity of
``J = 1`` (``q = 1`` lies in the P1 pressure space), serial = ``mpirun -n 2``, the vector
Neumann angle at a large load (beyond linear theory's), and the failure policy.

Test mesh (fast): ``G = 1, m = 1e-2, h_min = 2e-3, rate = 0.4`` (3623 DOFs), where
``γ²/(8 G m) ≪ 1`` for the small loads.
"""

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.fem
try:  # run as a script under mpirun (no conftest): PyPI's FEniCSx wheel loads its MPI first
    import dolfinx_solver  # noqa: E402,F401
except ImportError:  # Debian's python3-dolfinx: nothing to order
    pass
import dolfinx  # noqa: E402,F401  (installed by scripts/bootstrap.sh)

from ridge.runner.config import load_config  # noqa: E402
from ridge.problem.observables import surface_grid  # noqa: E402
from ridge.runner.solvers import SolverError  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
#: the linear FEM on the finite strain's element and mesh: every size given, so both solvers
#: mesh alike (the linear one fills zeros from the physics, the finite one from
#: ridge.meshes.defaults.LEGACY: issue 17)
SMALL = ['solver="fem"', 'case="static"', "G=1", "m=1e-2", "mesh.h_min=2e-3", "mesh.rate=0.4",
         "mesh.h_max=0.5", "mesh.tip_rate=0.4", "mesh.tip_radius=1e-3", "mesh.load_radius=1e-12",
         "mesh.h_load=2e-3", "fem.degree=2"]
FINITE = ['fem.kinematics="finite"']


def solve(overrides, points_per_decade=10):
    from ridge.fem.factory import create

    cfg = load_config(None, SMALL + list(overrides))
    p = cfg.params
    x = surface_grid(p.L, p.m, cfg.output.probes, points_per_decade, cfg.x_lo)
    solver = create(cfg, x, None)
    (_, prof), = list(solver.run())
    return prof, solver


def test_small_load_tends_to_linear_with_order_one():
    """(u_f − u_l)/u_l at the tip is O(γ): the ratio of the differences at 4γ and γ is 4."""
    gammas = (1e-3, 4e-3)
    rel = []
    for g in gammas:
        lin, _ = solve([f"gamma={g}"])
        fin, s = solve(FINITE + [f"gamma={g}", "finite.first_step=1"])
        i = lin.at(0.0)
        rel.append((fin.uy[i] - lin.uy[i]) / lin.uy[i])
        # the whole profile too: the slope within the same O(γ) relative band
        j = lin.at(0.01)
        assert abs(fin.slope[j] / lin.slope[j] - 1) < 0.1 * g  # measured 0.032 γ, 0.037 γ
    order = math.log(abs(rel[1] / rel[0])) / math.log(gammas[1] / gammas[0])
    # O(γ²) remainder of a relative O(γ) difference: measured order 1.00; 0.05 allows γ ≤ 4e-3
    assert abs(order - 1.0) < 0.05, (rel, order)
    # the coefficient c of (u_f − u_l)/u_l ≈ c γ: measured 0.0175 here (scripts/bench_finite.py);
    # it is a difference of two solutions, so a sign error or a wrong term would make it O(1)
    assert 0.01 < rel[0] / gammas[0] < 0.03


def test_newton_converges_quadratically():
    """One full load step (no continuation): the observed order of the residual sequence."""
    _, s = solve(FINITE + ["gamma=0.05", "finite.first_step=1", 'finite.line_search="basic"',
                           "finite.rtol=1e-14", "finite.atol=1e-14"])
    r = np.array(s.info["continuation"]["steps"][0]["residuals"])
    # residuals well above the round-off floor (measured 3.7e-15 = 3e-13 of the first):
    # measured 1.4e-2, 1.8e-4, 3.0e-6, 3.1e-10 -> orders 0.96, 2.24
    r = r[r > 1e-11 * r[0]]
    assert len(r) >= 4, r
    orders = np.log(r[2:] / r[1:-1]) / np.log(r[1:-1] / r[:-2])
    assert orders[-1] > 1.8, (r, orders)  # quadratic: 2, minus the pre-asymptotic bend


def test_incompressibility_to_solver_precision():
    """``∫(J − 1) dX = 0`` (q = 1 is in P1: the area is conserved to the Newton tolerance)
    and every P1 constraint row ``∫ q_i (J − 1)`` within the final residual norm."""
    _, s = solve(FINITE + ["gamma=0.3"])
    tip = s.info["tip"]
    final = s.info["continuation"]["steps"][-1]["residuals"][-1]
    assert tip["constraint_residual_max"] <= final + 1e-16
    assert abs(tip["area_change"]) < 1e-12  # area L·1 = 50: relative 2e-14, round-off
    # and J − 1 is not zero for free: the tip is strained (γ²/(8Gm) = 1.1)
    assert tip["dux_at_tip"] < -0.05


def test_vector_neumann_beats_linear_theory_at_large_gamma():
    """γ = 0.6, G = 1, m = 1e-2: the deformed tip angle approaches ``asin(γ/2)`` = 17.46°
    and lies above linear theory's ``atan(γ/2)`` = 16.70°, which it cannot reach by accident:
    the raw angle at 5 m is 19 % lower."""
    _, s = solve(FINITE + ["gamma=0.6"])
    tip = s.info["tip"]
    neumann, linear = math.degrees(math.asin(0.3)), math.degrees(math.atan(0.3))
    # m → 0 sequence (scripts/bench_finite.py, h_min = m/5): −19 %, −6.4 %, −1.9 % at
    # m = 0.1, 0.03, 0.01 (order ≈ 1 in m); measured −2.0 % on this test mesh (rate 0.4)
    assert abs(tip["tip_alpha"] / neumann - 1) < 0.03, tip
    assert tip["tip_alpha"] > linear * 1.01, tip  # linear theory is 4.3 % below Neumann
    assert abs(tip["neumann_residual"]) < 2 * 0.03 * 0.6, tip  # γ − 2 sin α, same band
    # the two sides (raw angles): equal up to the mesh's asymmetry (measured 1.5e-3°, 1e-4)
    assert abs(tip["tip_alpha_left"] - tip["tip_alpha_right"]) < 5e-4 * tip["tip_alpha_raw"]


def test_jacobian_is_the_derivative_of_the_residual_past_the_former_fold():
    """γ = 0.9, G = 1, m = 1e-2 (γ²/(8Gm) = 10, tip squeezed to ∂X u_x ≈ −0.74): continuation
    reaches the full load (it stopped at γ = 0.72 when UFL chose a quadrature degree per form),
    and there the Newton matrix applied to a direction equals the central difference of the
    residual (one quadrature rule for both)."""
    import dolfinx.fem.petsc as fpetsc

    from ridge.fem import compat

    _, s = solve(FINITE + ["gamma=0.9"])
    assert s.info["continuation"]["reached_load"] == 0.9
    assert s.info["tip"]["dux_at_tip"] < -0.7  # the strained tip that stopped the old solver
    w = compat.petsc_vec(s.w)
    w0 = w.copy()
    rng = np.random.default_rng(1)
    d = w.duplicate()
    # a small random direction, zero on the clamped DOFs (the matrix has their columns zeroed:
    # Newton never moves them); 1e-6 keeps the central difference in its O(ε²) range (1e-4
    # is already nonlinear at the squeezed tip, 1e-8 near round-off)
    d.setArray(rng.standard_normal(d.getLocalSize()) * 1e-6)
    fpetsc.set_bc(d, s.bcs)
    s._snes_jacobian(None, w0, s.A, s.A)
    Ad = d.duplicate()
    s.A.mult(d, Ad)
    diffs = []
    for eps in (1.0, 0.5):
        r = []
        for sign in (1, -1):
            x = w0.copy()
            x.axpy(sign * eps, d)
            s._snes_residual(None, x, s.b)
            r.append(s.b.copy())
        r[0].axpy(-1.0, r[1])
        r[0].scale(0.5 / eps)
        r[0].axpy(-1.0, Ad)
        diffs.append(r[0].norm() / Ad.norm())
    # a central difference is O(ε²): halving ε quarters the mismatch of a consistent Jacobian
    # (measured 5.2e-5 -> 1.3e-5); with a quadrature degree per form it stayed at 1.1 (γ = 0.72)
    assert diffs[0] < 1e-3, diffs
    assert diffs[1] < 0.35 * diffs[0], diffs


def test_dead_load_on_a_fine_tip_mesh_reaches_full_load_below_the_residual_floor():
    """Issue 23: ``G = 0.3, γ = 0.2``, dead load, tip mesh ``h_min = 2e-5`` (``L = 10``: 3099
    DOFs). The residual's round-off floor (measured 3e-12 … 1.1e-11, growing with the tip
    strain) lies above ``atol = rtol ×`` the load vector's norm (3.5e-12, shrinking with the
    mesh): every step past γ ≈ 0.17 had converged but could not say so (reasons −6, −5), and
    continuation stopped at γ = 0.168. The correction test stops them; the state is the one
    an independent Newton (plain P2–P1, no line search, stopping on ‖δw‖ ≤ 1e-10 ‖w‖) reaches
    on the same mesh: u_y(0) = 0.0522471017 both."""
    prof, s = solve(FINITE + ["G=0.3", 'finite.load="reference"', "mesh.h_min=2e-5", "L=10",
                              "gamma=0.2"])
    cont = s.info["continuation"]
    assert cont["reached_load"] == 0.2, cont.get("failures")
    atol = s.info["newton_tolerances"]["atol"]
    # the mechanism: a step that ended on the correction test with its residual above atol
    floor = [st for st in cont["steps"] if st["reason"] == 4]
    assert floor and all(st["residuals"][-1] > atol for st in floor), cont["steps"]
    # both Newtons stop at 1e-10 of the state: the values agree to ~1e-9 (measured 1e-10
    # relative); 1e-7 is far below the 4e-3 between this mesh and h_min = 2e-3
    uy0 = prof.uy[prof.at(0.0)]
    assert abs(uy0 / 0.0522471017 - 1) < 1e-7, uy0
    assert s.info["tip"]["dux_at_tip"] < -0.6  # the squeezed tip (γ²/(8Gm) = 1.7)


def test_newton_stops_on_its_correction_when_no_residual_test_can():
    """``rtol = atol = 0``: no residual reaches zero, so only the error-oriented test
    (``[finite] step_tolerance``, the full Newton correction against the state) ends the
    solve, at the state the residual tests give (both within 1e-10 of the state's norm);
    with ``step_tolerance = 0`` the same solve cannot converge."""
    base = FINITE + ["gamma=0.05", "finite.first_step=1"]
    ref, _ = solve(base)
    prof, s = solve(base + ["finite.rtol=0", "finite.atol=0"])
    step, = s.info["continuation"]["steps"]
    assert step["reason"] == 4, step  # SNES_CONVERGED_SNORM_RELATIVE
    assert step["iterations"] <= 6, step  # measured 5 (quadratic: 4 reach rtol = 1e-10)
    i = ref.at(0.0)
    assert abs(prof.uy[i] / ref.uy[i] - 1) < 1e-9, (prof.uy[i], ref.uy[i])  # measured 0
    with pytest.raises(SolverError, match="continuation failed"):
        solve(base + ["finite.rtol=0", "finite.atol=0", "finite.step_tolerance=0",
                      "finite.max_iterations=8", "finite.min_step=0.5"])


def test_a_line_search_failing_at_the_residual_floor_is_convergence():
    """At the residual's round-off floor no step decreases the residual, so the line search
    fails (SNES reason −6) — made certain here by ``bt`` with ``minlambda = 0.9`` (any
    backtracking fails). When the Newton correction from that state is within
    ``step_tolerance``, the state has converged (reason 4, marked in the record); with
    ``step_tolerance = 1e-15`` (below the floor of the correction, measured 1.7e-13 of a state
    of norm ~1) the same solve fails."""
    from petsc4py import PETSc

    from ridge.fem.factory import create

    def run(extra):
        cfg = load_config(None, SMALL + FINITE + ["gamma=0.05", "finite.first_step=1",
                                                  "finite.rtol=0", "finite.atol=0",
                                                  "finite.min_step=0.5"] + extra)
        p = cfg.params
        s = create(cfg, surface_grid(p.L, p.m, (), 4, cfg.x_lo), None)
        PETSc.Options()[f"{s.snes.getOptionsPrefix()}snes_linesearch_minlambda"] = 0.9
        s.snes.setFromOptions()
        (_, prof), = list(s.run())
        return prof, s

    prof, s = run([])
    step, = s.info["continuation"]["steps"]
    # PETSc 3.18 (Debian 12): bt fails at the floor and the state is accepted there, marked;
    # PETSc 3.22 (Debian 13) ends the same solve on the correction test before its line search
    # fails: converged (reason 4) either way, to the same state
    assert step["reason"] == 4, step
    from petsc4py import PETSc as _P
    if _P.Sys.getVersion() < (3, 20, 0):
        assert step.get("line_search_failed_at_floor"), step
    ref, _ = solve(FINITE + ["gamma=0.05", "finite.first_step=1"])
    uy0, uy0_ref = prof.uy[prof.at(0.0)], ref.uy[ref.at(0.0)]
    assert abs(uy0 / uy0_ref - 1) < 1e-9, (uy0, uy0_ref)  # both within 1e-10 of the state
    with pytest.raises(SolverError, match="SNES reason -6"):
        run(["finite.step_tolerance=1e-15"])


def test_a_failed_load_step_halves_the_increment_it_attempted():
    """Step control: after a failure the next attempt from the same state tries half the
    increment just tried. With the increment clipped at the end of the span (inc ≥ 2(1 − λ))
    halving ``inc`` itself kept the target at γ: the same Newton from the same state again
    (measured, G = 0.3 dead load, h_min = 2e-5: γ = 0.2 attempted twice from 0.15 with the
    same residuals; here 15 failed attempts before, 12 after)."""
    _, s = solve(FINITE + ["gamma=0.6", "finite.first_step=0.5", "finite.grow=4",
                           "finite.max_iterations=4", "finite.easy_iterations=10"])
    cont = s.info["continuation"]
    assert cont["reached_load"] == 0.6
    failures = cont["failures"]
    for rec in cont["steps"] + failures:  # what was recorded is what was attempted
        assert math.isclose(rec["load"] - rec["from"], rec["increment"], rel_tol=1e-12), rec
    clipped = 0
    for a, b in zip(failures, failures[1:]):
        if a["from"] == b["from"]:  # a retry from the same state: half the increment
            assert math.isclose(b["increment"], 0.5 * a["increment"], rel_tol=1e-12), (a, b)
            clipped += a["load"] == 0.6
    assert clipped >= 1, failures  # the case that repeated itself: a failed attempt at γ


@pytest.mark.parametrize("callback", ["_assemble_residual", "_assemble_jacobian"])
@pytest.mark.parametrize("raised", [KeyboardInterrupt, RuntimeError])
def test_what_a_newton_callback_raises_stops_the_solve(monkeypatch, callback, raised):
    """Ctrl-C (KeyboardInterrupt) or a fault in our own code inside SNES's callbacks is raised
    from the solve, not taken for a Newton failure: petsc4py 3.22 (Debian 13) turns it into a
    PETSc error, which the continuation retried with half the step, so a stopped study (SIGINT
    during a finite-strain run) finished as if never stopped (exit 0, CI at e75a9d7)."""
    from ridge.fem import finite_strain
    from ridge.fem.factory import create

    cfg = load_config(None, SMALL + FINITE + ["gamma=0.3"])
    p = cfg.params
    solver = create(cfg, surface_grid(p.L, p.m, cfg.output.probes, 10, cfg.x_lo), None)
    calls, real = [], getattr(finite_strain, callback)

    def failing(*args):
        calls.append(1)
        if len(calls) == 3:  # within the first load step's Newton
            raise raised("injected")
        return real(*args)

    monkeypatch.setattr(finite_strain, callback, failing)
    with pytest.raises(raised, match="injected"):
        list(solver.run())
    assert len(calls) == 3  # not called again: no retry with a smaller step
    assert solver.info["continuation"]["failed_attempts"] == 0
    solver.close()


@pytest.fixture
def ctrl_c():
    """SIGINT raising KeyboardInterrupt, as in a terminal, for the test (``make test &`` in a
    shell script would start it with SIGINT inherited ignored)."""
    import signal

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def test_ctrl_c_in_a_newton_solve_stops_at_its_end(monkeypatch, ctrl_c):
    """SIGINT while SNES calls back into Python: the Newton solve ends as it would have, then
    KeyboardInterrupt is raised from the continuation (no retry, nothing taken for a failed
    step). On Debian 13's CI (petsc4py 3.22) the stop was taken for a failed Newton and lost: a
    stopped suite finished with exit 0."""
    import os
    import signal

    from ridge.fem import finite_strain
    from ridge.fem.factory import create

    cfg = load_config(None, SMALL + FINITE + ["gamma=0.3"])
    p = cfg.params
    solver = create(cfg, surface_grid(p.L, p.m, cfg.output.probes, 10, cfg.x_lo), None)
    calls, real = [], finite_strain._assemble_residual

    def residual(*args):
        calls.append(1)
        if len(calls) == 2:   # the first load step's Newton, after its first residual
            os.kill(os.getpid(), signal.SIGINT)
        return real(*args)

    monkeypatch.setattr(finite_strain, "_assemble_residual", residual)
    with pytest.raises(KeyboardInterrupt):
        list(solver.run())
    cont = solver.info["continuation"]
    assert cont["failed_attempts"] == 0 and cont["steps"] == []   # stopped in step 1, no retry
    assert len(calls) > 2   # the solve went on to its end after the signal
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler   # given back
    solver.close()


def test_a_held_stop_keeps_an_ignored_sigint_ignored(ctrl_c):
    """stops.held holds only Python handlers: an ignored SIGINT stays ignored (nohup-like
    starts), and outside the main thread nothing is changed."""
    import os
    import signal
    import threading

    from ridge.runner.stops import held

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with held():
        os.kill(os.getpid(), signal.SIGINT)
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    seen = []

    def other():
        with held():
            seen.append(signal.getsignal(signal.SIGINT))
    t = threading.Thread(target=other)
    t.start()
    t.join()
    assert seen == [signal.SIG_IGN]


def test_point_load_corner_converges_to_vector_neumann_with_h():
    """de Pascalis et al.'s case (``G = 2.7, γ = 1.33``) with the line force as a point force
    at the contact-point vertex (the ``m → 0`` problem): the corner half-angle (one-sided
    slopes at ``X = 0∓``) tends to ``asin(γ/2)`` with order 1 in ``h_min``; linear theory's
    ``atan(γ/2)`` is 19 % lower, so it cannot be met by accident."""
    rel = []
    hs = (1e-2, 1e-3)
    neumann = math.degrees(math.asin(1.33 / 2))
    for h in hs:
        _, s = solve(FINITE + ['finite.load="point"', "G=2.7", "gamma=1.33", f"mesh.h_min={h}",
                               "mesh.rate=0.2"])
        tip = s.info["tip"]
        rel.append(tip["tip_alpha_corner"] / neumann - 1)
    order = math.log(rel[0] / rel[1]) / math.log(hs[0] / hs[1])
    # measured −2.0e-2, −1.8e-3: order 1.05 (the corner's first element, O(h)); ±0.25 for the
    # pre-asymptotic bend of the coarse level
    assert abs(order - 1.0) < 0.25, (rel, order)
    assert abs(rel[1]) < 3e-3, rel  # the 1 % target at h_min = 1e-3 with room
    # and the extrapolation from 2.5 h_min outside agrees (measured −5.3e-3 at h_min = 1e-3)
    assert abs(tip["tip_alpha"] / neumann - 1) < 0.01, tip


# a short time grid reaching t = 30 (30 creep times): 2 steps a block from 1e-3, ×2, up to 4
GROWTH = ['case="growth"', "time.t_end=30", "time.dt_first=1e-3", "time.steps_per_block=2",
          "time.dt_max=4", "output.snapshots=[0.0,30.0]", "output.fields=false"]


def march(overrides):
    from ridge.fem.factory import create
    from ridge.runner.driver import time_grid

    cfg = load_config(None, SMALL + GROWTH + list(overrides))
    p = cfg.params
    x = surface_grid(p.L, p.m, cfg.output.probes, 10, cfg.x_lo)
    solver = create(cfg, x, time_grid(cfg))
    return [(t, prof) for t, prof in solver.run()], solver


def test_finite_zener_growth_tends_to_linear_and_to_the_static_limits():
    """The finite-strain Zener (fem/finite_zener.py) against the linear FEM's growth history on
    the same mesh and time grid: ``(u_f − u_l)/u_l`` at the tip is ``O(γ)`` at every time (the
    ratio of the differences at 4γ and γ is 4); and its ``0⁺`` and late states are the static
    finite-strain solves at the moduli ``G + G1`` and ``G`` (the same discrete problems: Newton
    tolerance, and ``e^{−30}`` of relaxation left)."""
    gammas = (1e-3, 4e-3)
    rel = []
    for g in gammas:
        fin, s = march(FINITE + [f"gamma={g}"])
        lin, _ = march([f"gamma={g}"])
        assert [t for t, _ in fin] == [t for t, _ in lin]
        i = fin[0][1].at(0.0)
        rel.append(np.array([(f.uy[i] - l.uy[i]) / l.uy[i] for (_, f), (_, l) in zip(fin, lin)]))
    ratio = rel[1] / rel[0]
    # O(γ²) remainder of an O(γ) difference: measured ratio 4.0 (static: order 1.00)
    assert np.all(np.abs(np.log(ratio) / math.log(4.0) - 1.0) < 0.05), ratio
    # the coefficient runs from the 0⁺ one (stiff, G + G1 = 101) to the relaxed one (G = 1):
    # measured 1.3e-3 and 0.0175 γ (the static value at G = 1, scripts/bench_finite.py)
    assert 0.01 < rel[0][-1] / gammas[0] < 0.03 and rel[0][0] < 0.2 * rel[0][-1], rel[0]
    g = gammas[1]
    stiff, _ = solve(FINITE + [f"gamma={g}", "G=101"])
    soft, _ = solve(FINITE + [f"gamma={g}"])
    uy0, uyinf = fin[0][1].uy[i], fin[-1][1].uy[i]
    # 0⁺: the same discrete problem as the stiff static solve (Newton to rtol 1e-10)
    assert abs(uy0 / stiff.uy[i] - 1) < 1e-8, (uy0, stiff.uy[i])
    # t = 30: the recursion's steady state is exact, but it is approached by the scheme's
    # damping, not by e^{−t}: 6 steps of Δ = 4 (Δ/τ ≈ 4, BDF2-like factor ≈ 0.3 a step) on
    # the e^{−8} left at t = 8 leave ~3e-7 (measured 5.7e-7); a wrong arm would be O(G1/G)
    assert abs(uyinf / soft.uy[i] - 1) < 3e-6, (uyinf, soft.uy[i])
    # and the history columns are there at every time
    assert all(math.isfinite(p.extra["tip_alpha"]) for _, p in fin)


def test_finite_zener_decay_superposes_with_growth_to_order_gamma():
    """Decay (load removed from the relaxed finite-strain state) plus growth equals the static
    state in linear theory at every time; in finite strain the defect
    ``(u_decay + u_growth − u_static)/u_static`` at the tip is ``O(γ)`` (ratio 4 between 4γ and
    γ; measured −1.67e-3 γ at ``0⁺``, −8.1e-3 γ at step 10), and the decay ends unloaded (the
    same ~6e-7 of the scheme's damping as the growth's late state)."""
    defects = []
    for g in (1e-3, 4e-3):
        dec, _ = march(FINITE + [f"gamma={g}", 'case="decay"'])
        gro, _ = march(FINITE + [f"gamma={g}"])
        st, _ = solve(FINITE + [f"gamma={g}"])
        i = st.at(0.0)
        defects.append(np.array([(d.uy[i] + q.uy[i] - st.uy[i]) / st.uy[i]
                                 for (_, d), (_, q) in zip(dec[:11], gro[:11])]))
        assert abs(dec[-1][1].uy[i]) < 3e-6 * st.uy[i]  # measured 5.7e-7
    ratio = defects[1] / defects[0]
    assert np.all(np.abs(np.log(ratio) / math.log(4.0) - 1.0) < 0.05), ratio  # measured 4.00
    assert np.all(np.abs(defects[0]) < 0.05 * 1e-3), defects[0]  # an O(1) slip would be ~1


def test_prestretched_layer_is_in_equilibrium_before_the_load():
    """``[material] prestretch = λ``: at ``Γ = 0`` the uniform pre-stretch with the pressure
    ``p₀ = G (λ⁻² − 1)`` has zero residual (traction-free top, uniform stress); with ``p = 0``
    instead the top carries ``σ_yy = G (λ⁻² − 1)`` and the residual is O(G)."""
    from ridge.fem import compat
    from ridge.fem.finite_strain import _assemble_residual
    from ridge.fem.factory import create

    cfg = load_config(None, SMALL + FINITE + ["material.prestretch=1.5", "gamma=0.1"])
    x = surface_grid(cfg.params.L, cfg.params.m, (), 4, cfg.x_lo)
    s = create(cfg, x, None)
    vec = compat.petsc_vec(s.w)
    _assemble_residual(s.b, s._R, s._J, s.bcs, vec)
    at_p0 = s.b.norm()
    _, q_to_w = compat.collapse(s.W.sub(1))
    s.w.x.array[q_to_w] = 0.0
    _assemble_residual(s.b, s._R, s._J, s.bcs, vec)
    at_zero = s.b.norm()
    assert at_p0 < 1e-12 * at_zero, (at_p0, at_zero)  # round-off of a uniform stress
    assert at_zero > 0.1 * abs(cfg.params.G * (1.5 ** -2 - 1))  # the top traction is there


def test_stretched_tip_still_obeys_vector_neumann():
    """``prestretch = 2`` with the point load (``G = 1, γ = 0.6, h_min = 1e-3``): with a constant
    surface energy (no Shuttleworth effect) the elastic stress stays integrable at the tip, so
    the corner half-angle is ``asin(γ/2)`` whatever the stretch (measured −3.0e-4, as unstretched
    −5.2e-4: the O(h) of the corner), while the ridge itself changes (``u_y(0)`` 7.6 % lower:
    the stretch is there)."""
    neumann = math.degrees(math.asin(0.3))
    out = {}
    for lam in (1.0, 2.0):
        prof, s = solve(FINITE + ['finite.load="point"', "gamma=0.6", "mesh.h_min=1e-3",
                                  "mesh.rate=0.2", f"material.prestretch={lam}"])
        out[lam] = (s.info["tip"]["tip_alpha_corner"], prof.uy[prof.at(0.0)])
    for lam, (alpha, _) in out.items():
        assert abs(alpha / neumann - 1) < 2e-3, (lam, alpha)  # 4x the measured O(h) error
    assert out[2.0][1] < 0.95 * out[1.0][1], out  # measured 0.0894 against 0.0967


def _cli(args, **kw):
    env = dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.run([sys.executable, "-m", "ridge", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=600, **kw)


def _sets(overrides):
    return [a for o in overrides for a in ("--set", o)]


def test_the_default_mesh_resolves_the_load_and_keeps_what_mesh_sets():
    """[mesh] zeros: the sizes the solver was verified on (LEGACY) and a load zone of elements
    of m/5 within 3m (ridge.meshes.defaults.finite_reference_base); an explicit zone, a coarser
    h_min and a point load (no width) keep their own; the solver meshes with exactly that."""
    from ridge.fem.factory import create
    from ridge.meshes.defaults import LEGACY, finite_reference_base
    from ridge.meshes.options import MeshOptions

    zone = finite_reference_base(MeshOptions(), 1e-2)
    assert (zone.load_radius, zone.h_load, zone.h_min) == (3e-2, 2e-3, LEGACY["h_min"])
    assert finite_reference_base(MeshOptions(h_min=5e-3), 1e-2).h_load == 5e-3  # never finer
    own = finite_reference_base(MeshOptions(load_radius=1e-12, h_load=2e-3), 1e-2)
    assert (own.load_radius, own.h_load) == (1e-12, 2e-3)
    assert finite_reference_base(MeshOptions(), None).load_radius == LEGACY["load_radius"]
    cfg = load_config(None, ['solver="fem"', 'case="static"', "G=2.7", "gamma=1.33", "m=1e-2"]
                      + FINITE)
    p = cfg.params
    solver = create(cfg, surface_grid(p.L, p.m, cfg.output.probes, 10, cfg.x_lo), None)
    assert solver.mesh_options == zone


def test_a_default_run_of_de_pascalis_case_passes_ridge_verify(tmp_path):
    """G = 2.7, gamma = 1.33, m = 1e-2 on the default mesh: ridge verify (against the FEM on that
    mesh refined 2x, with 3x their difference as its bound) passes. Without the load zone it
    failed 4 of 10 checks (the slope at x = m 1.7 % off; measured). 14 s: three runs."""
    out = tmp_path / "run"
    cfg = tmp_path / "c.toml"
    cfg.write_text("")
    proc = _cli(["run", str(cfg), "--out", str(out), "--quiet", *_sets(
        ['solver="fem"', 'case="static"', "G=2.7", "gamma=1.33", "m=1e-2"] + FINITE)])
    assert proc.returncode == 0, proc.stderr[-2000:]
    proc = _cli(["verify", str(out)])
    assert proc.returncode == 0 and "PASS (1336 points in 10 checks)" in proc.stdout, \
        proc.stdout[-3000:] + proc.stderr[-2000:]


def test_failed_continuation_exits_one_and_keeps_its_state(tmp_path):
    """One Newton iteration per step and no halving room: the first step cannot converge."""
    out = tmp_path / "run"
    cfg = tmp_path / "c.toml"
    cfg.write_text("")
    proc = _cli(["run", str(cfg), "--out", str(out), *_sets(SMALL + FINITE + [
        "gamma=0.5", "finite.max_iterations=1", "finite.first_step=0.5",
        "finite.min_step=0.3"])])
    assert proc.returncode == 1, proc.stderr[-2000:]
    assert "continuation failed" in proc.stderr and "load step 0" in proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed"
    cont = summary["solver_info"]["continuation"]
    assert cont["reached_load"] == 0.0 and cont["failed_attempts"] == 1  # 0.5 γ, halved to 0.25 γ < min_step
    # the fields of the last converged state (here the unloaded one), .pvd or .bp
    files = summary["solver_info"]["fields"]["files"]
    assert len(files) == 2 and all((out / "fields" / f).exists() for f in files)


def test_tip_alpha_and_neumann_residual_are_history_columns(tmp_path):
    """``ridge run`` writes the solver's ``tip_alpha`` and ``neumann_residual`` into
    ``history.csv`` (the format's ``solver_columns``), and they hold what they claim: the angle
    within 1 % of ``asin(γ/2)`` (point load, γ = 1: measured −4e-4 at h_min = 1e-3) and the
    residual equal to ``γ − 2 sin α`` of that very angle (an identity, to the CSV's digits)."""
    from ridge.verification.format import load_result

    out = tmp_path / "run"
    cfg = tmp_path / "c.toml"
    cfg.write_text("")
    proc = _cli(["run", str(cfg), "--out", str(out), *_sets(SMALL + FINITE + [
        'finite.load="point"', "gamma=1.0"])])
    assert proc.returncode == 0, proc.stderr[-2000:]
    header = (out / "history.csv").read_text().splitlines()[0].split(",")
    assert header[-2:] == ["tip_alpha", "neumann_residual"], header
    res = load_result(out)
    alpha = float(np.genfromtxt(out / "history.csv", delimiter=",", names=True)["tip_alpha"])
    resid = float(np.genfromtxt(out / "history.csv", delimiter=",",
                                names=True)["neumann_residual"])
    assert abs(alpha / math.degrees(math.asin(0.5)) - 1) < 0.01, alpha
    assert abs(resid - (1.0 - 2 * math.sin(math.radians(alpha)))) < 1e-9, (alpha, resid)
    assert any("tip_alpha" in n and "not verified" in n for n in res.notes), res.notes


def test_failed_zener_step_exits_one_names_the_step_and_keeps_the_history(tmp_path):
    """Growth with the Gaussian load on a soft layer (``G = 0.05, γ = 0.3, m = 1e-2``): fine at
    ``0⁺`` (modulus ``G + G1``), but as the layer relaxes the squeeze ``γ²/(8Gm)`` heads for 22
    and a time step's Newton fails (measured: step 15, t = 0.382). The run exits 1 naming that
    step and time, ``history.csv`` holds every step before it, and the fields of the last
    converged state are written."""
    import re

    out = tmp_path / "run"
    cfg = tmp_path / "c.toml"
    cfg.write_text("")
    proc = _cli(["run", str(cfg), "--out", str(out), *_sets(SMALL + FINITE + [
        "G=0.05", "gamma=0.3", 'case="growth"', "time.t_end=30", "time.dt_first=1e-3",
        "time.steps_per_block=2", "time.dt_max=4", "output.snapshots=[0.0,30.0]"])])
    assert proc.returncode == 1, proc.stderr[-2000:]
    hit = re.search(r"Newton failed .* at step (\d+) \(t = ([0-9.e+-]+)\)", proc.stderr)
    assert hit, proc.stderr[-2000:]
    step, t = int(hit.group(1)), float(hit.group(2))
    assert step > 0 and t > 0  # a time step, not the 0⁺ load continuation
    rows = (out / "history.csv").read_text().splitlines()
    assert len(rows) == 1 + step, (len(rows), step)  # header + steps 0 … step−1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed"
    files = summary["solver_info"]["fields"]["files"]
    assert any("at_failure" in f for f in files)
    assert all((out / "fields" / f).exists() for f in files)


@pytest.mark.parametrize("bad, key", [(["finite.quadrature_degree=1"],
                                       "[finite] quadrature_degree"),
                                      (['fem.kinematics="linear"', "material.prestretch=2"],
                                       "[material] prestretch"),
                                      (["finite.first_step=0"], "[finite] first_step"),
                                      (['finite.load="follower"'], "[finite] load")])
def test_bad_input_exits_two_writes_nothing(tmp_path, bad, key):
    out = tmp_path / "run"
    cfg = tmp_path / "c.toml"
    cfg.write_text("")
    proc = _cli(["run", str(cfg), "--out", str(out), *_sets(SMALL + FINITE + bad)])
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert key in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert not out.exists()


def _mpi_main(out):
    from mpi4py import MPI

    prof, s = solve(FINITE + ["gamma=0.3"])
    res = np.concatenate([prof.ux, prof.uy, prof.slope, [s.info["tip_alpha"]]])
    # and the finite Zener's internal variables (quadrature points of owned cells): a short
    # growth to t = 0.1, its last profile
    hist, _ = march(FINITE + ["gamma=0.3", "time.t_end=0.1", "output.snapshots=[0.0,0.1]"])
    last = hist[-1][1]
    res = np.concatenate([res, last.uy, last.slope, [last.extra["tip_alpha"]]])
    everyone = MPI.COMM_WORLD.gather(res)
    if MPI.COMM_WORLD.rank == 0:
        for other in everyone[1:]:
            if not np.array_equal(other, everyone[0]):
                raise SystemExit("ranks yielded different profiles")
        np.save(out, res)


@pytest.mark.mpi
def test_serial_equals_two_ranks(tmp_path):
    results = []
    for n in (1, 2):
        out = tmp_path / f"np{n}.npy"
        cmd = [sys.executable, __file__, str(out)]
        if n > 1:
            cmd = [shutil.which("mpirun"), "-n", "2", *cmd]
        env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
                   OMPI_MCA_rmaps_base_oversubscribe="1", OMP_NUM_THREADS="1")
        proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True,
                              timeout=600)
        assert proc.returncode == 0, proc.stderr[-2000:]
        results.append(np.load(out))
    serial, parallel = results
    # Newton to rtol 1e-10 on each, MUMPS's parallel elimination order: the states agree to
    # the Newton tolerance times the condition of the problem (measured below 1e-9)
    assert np.max(np.abs(serial - parallel)) < 1e-7 * np.max(np.abs(serial))


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    _mpi_main(sys.argv[1])
