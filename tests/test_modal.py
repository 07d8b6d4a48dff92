"""The modal time method (``[time] method = "modal"``, ridge/time/modal.py, fem/modal.py,
bem_reference/modal.py): no time error, so it is the limit the stepped histories converge to.

- the core: each mode's closed-form step response against a numerical inverse Laplace
  transform, its arm variables against the mode's own equation, the pencil's modes against
  direct solves;
- modal = stepped with tiny steps (BEM and FEM, Zener and a three-arm Prony), the stepped error
  falling at the recursion's order onto the modal history;
- decay = static − growth, the 0⁺ and relaxed states = direct solves at G0 and G∞;
- exact vs modal on the paper's case (BEM: what is left is the layout's error);
- serial = ``mpirun -n 2``; the fallback to stepping; the refusals (one line, exit 2).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from ridge.runner.config import parse_config
from ridge.runner.driver import time_grid
from ridge.problem.material import Material
from ridge.time.modal import (ModalHistory, arm_response, check_applicable, decompose,
                         load_fixed_in_space, step_response)
from ridge.problem.parameters import Case
from ridge.problem.schema import ConfigError

ROOT = Path(__file__).resolve().parents[1]
RIDGE = str(Path(sys.executable).with_name("ridge"))
PRONY3 = [[60.0, 1e-3], [30.0, 2e-2], [10.0, 0.3]]

# --- the core ----------------------------------------------------------------------------------


@pytest.mark.parametrize("material", [Material.zener(0.1, 100.0), Material.prony(0.1, PRONY3)],
                         ids=["zener", "prony3"])
def test_step_response_is_the_inverse_laplace_transform(material):
    """``φ(t) = L⁻¹[1/(s (κ μ(s) + σ))]`` against Weideman's Talbot inversion (exact/talbot.py,
    40 nodes: accurate to ~1e−10 here, measured against the closed forms of exact/layer.py)."""
    from ridge.exact.talbot import invert

    kappa = np.array([1.0, 2.0, 0.3, 1.0])
    sigma = np.array([0.0, 5.0, 1e3, 0.02])
    t = np.array([1e-4, 1e-3, 1e-2, 0.3, 3.0, 30.0])
    phi = step_response(material, kappa, sigma, t)
    for j in range(len(kappa)):
        ref = invert(lambda s: 1.0 / (s * (kappa[j] * material.mu_arms(s) + sigma[j])), t, N=40)
        assert np.max(np.abs(phi[j] / ref - 1.0)) < 1e-9
    # identities: φ(0⁺) = 1/(κ G0 + σ), φ(∞) = 1/(κ G∞ + σ) (round-off of the residue sums)
    ends = step_response(material, kappa, sigma, [0.0, math.inf])
    assert np.allclose(ends[:, 0] * (kappa * material.G0 + sigma), 1.0, rtol=1e-12, atol=0)
    assert np.allclose(ends[:, 1] * (kappa * material.G_inf + sigma), 1.0, rtol=1e-14, atol=0)


def test_arm_variables_satisfy_the_mode_equation():
    """In time, a mode obeys ``κ (G∞ φ + Σ_i w_i) + σ φ = 1`` for ``t > 0`` (the stress of the
    spring and the arms balancing the unit load): an identity the closed forms must meet to
    round-off, and that fails if one arm's variable is wrong."""
    mat = Material.prony(0.1, PRONY3)
    kappa, sigma = np.array([1.0, 0.5, 3.0]), np.array([0.0, 2.0, 40.0])
    t = np.geomspace(1e-6, 50.0, 200)
    phi = step_response(mat, kappa, sigma, t)
    w = arm_response(mat, kappa, sigma, t)
    lhs = kappa[:, None] * (mat.G_inf * phi + w.sum(axis=0)) + sigma[:, None] * phi
    assert np.max(np.abs(lhs - 1.0)) < 1e-12
    # and a mode's arm i at 0⁺ holds G_i φ(0⁺) (nothing has relaxed yet)
    w0 = arm_response(mat, kappa, sigma, [0.0])[:, :, 0]
    g = np.array([a.G for a in mat.arms])
    assert np.allclose(w0, g[:, None] / (kappa * mat.G0 + sigma)[None, :], rtol=1e-13, atol=0)


@pytest.mark.parametrize("symmetric", [True, False])
def test_modes_reproduce_direct_solves(symmetric):
    """``(μK + S)⁻¹ f`` from the modes equals ``numpy.linalg.solve`` over the modulus range
    (round-off: cond(μK + S) ~ 1e3 here, so 1e−11)."""
    rng = np.random.default_rng(7)
    n = 30
    A = rng.standard_normal((n, n))
    K = A @ A.T + n * np.eye(n)
    B = rng.standard_normal((n, n))
    S = B @ B.T
    if not symmetric:
        K = K + 0.3 * rng.standard_normal((n, n))
        S = S + 0.3 * rng.standard_normal((n, n))
    modes = decompose(K, S, symmetric=symmetric)
    f = rng.standard_normal(n)
    for mu in (0.1, 1.0, 100.0):
        ref = np.linalg.solve(mu * K + S, f)
        got = modes.solve(mu, f)
        assert np.max(np.abs(got - ref)) < 1e-11 * np.max(np.abs(ref))


# --- BEM -----------------------------------------------------------------------------------------
#: a small BEM layout (130 unknowns on the half top) and a wide load: steps are cheap
BEM_SMALL = {"solver": "bem", "geometry": {"L": 10.0}, "load": {"m": 1e-2},
             "bem": {"ends": 10, "base": 40, "top": 160},
             "output": {"snapshots": [0.0, 0.5], "fields": False}}
X = np.array([0.0, 0.01, 1.0])


def _cfg(base, case="growth", material=None, **time):
    raw = json.loads(json.dumps(base))
    raw["case"] = case
    raw["time"] = {"t_end": 0.5, **time}
    if material is not None:
        raw["material"] = material
    return parse_config(raw)


def _bem_history(cfg):
    from ridge.bem.factory import create as step_create
    from ridge.bem.modal import create as modal_create

    create = modal_create if cfg.time.method == "modal" else step_create
    solver = create(cfg, X, time_grid(cfg))
    out = np.array([(t, p.uy[0], p.slope[1], p.slope[2]) for t, p in solver.run()])
    return out, solver.info


def _tiny(spb: int) -> dict:
    """The default grid with every step divided by spb/32: the same blocks, finer."""
    return {"steps_per_block": spb, "dt_first": 1e-5 * 32 / spb, "dt_max": 0.05 * 32 / spb}


def _rel(a, b):
    """Largest difference of each column (uy(0), slope(0.01), slope(1)) over the history,
    relative to the column's largest magnitude."""
    return np.max(np.abs(a[:, 1:] - b[:, 1:]) / np.abs(b[:, 1:]).max(axis=0))


@pytest.mark.parametrize("material", [None, {"model": "prony", "G": 0.1, "arms": PRONY3}],
                         ids=["zener", "prony3"])
def test_bem_modal_is_the_limit_of_tiny_steps(material):
    """Stepped with steps 8x and 32x smaller than the default grid's: the stepped history falls
    onto the modal one at the recursion's order (≥ 2: a factor ≥ 16 for 4x smaller steps;
    measured 64, its creep-regime third order) and is within 1e−8 of it (measured 1.3e−9
    at 32x for the Zener, 1.6e−10 at 64x). A modal history off by δ would stall the ratio
    once the step error is below δ."""
    err = {}
    for spb in (256, 1024):
        step, _ = _bem_history(_cfg(BEM_SMALL, material=material, **_tiny(spb)))
        modal, info = _bem_history(_cfg(BEM_SMALL, material=material, method="modal",
                                        **_tiny(spb)))
        assert info["time_method"]["method"] == "modal", info["time_method"]
        assert np.array_equal(step[:, 0], modal[:, 0])
        err[spb] = _rel(step, modal)
    assert err[1024] < 1e-8, err
    assert err[256] / err[1024] > 16.0, err


def _bem_reduced_and_full(base, material=None, stiffness=0.0):
    """The BEM_SMALL pencil's growth history (the top unknowns over the default grid) from the
    reduced basis and from the full decomposition, and the basis' report."""
    from ridge.bem.modal import BemSolver, reduced_modes
    from ridge.time.modal import ModalHistory, decompose

    raw = json.loads(json.dumps(base))
    raw["surface"] = {"stiffness": stiffness, "stiffness_inside": stiffness}
    cfg = _cfg(raw, material=material, method="modal")
    grid = time_grid(cfg)
    system = BemSolver(cfg, X, grid).system
    f = system.load_vector(cfg.tension.total_load(cfg.load))
    out = []
    reduced, info = reduced_modes(system.B, system.C, f, cfg.material, cfg.time.modal_rtol)
    for modes in (reduced, decompose(system.B, system.C)):
        if modes is None:
            return None, None, info, system.n_unknowns
        hist = ModalHistory(cfg.material, modes, modes.left @ f, 1.0)
        out.append((modes.right @ hist.coefficients(Case.GROWTH, grid.times)).real)
    return out[0], out[1], info, system.n_unknowns


@pytest.mark.parametrize("material,stiffness", [
    (None, 0.0), (None, 5.0), ({"model": "prony", "G": 0.1, "arms": PRONY3}, 5.0),
    ({"model": "power-law", "G": 0.1, "n": 0.5, "tau_c": 1.0}, 0.0)],
    ids=["zener", "zener-shuttleworth", "prony3-shuttleworth", "power-law"])
def test_bem_reduced_basis_gives_the_full_decomposition_s_history(material, stiffness):
    """The BEM's modes from a rational Krylov basis (bem_reference/modal.py) against every
    mode of the 319-unknown pencil: the growth history of every top unknown agrees to 1e−10
    of its largest value (measured 5.9e−13 to 3.9e−12: the full decomposition's own error
    against the direct solves is 1e−12 to 1e−11), from a basis of at most a quarter of the
    unknowns (48–64 measured)."""
    reduced, full, info, n = _bem_reduced_and_full(BEM_SMALL, material, stiffness)
    assert reduced is not None, info
    assert info["size"] <= n // 4, info
    assert np.abs(reduced - full).max() < 1e-10 * np.abs(full).max()


def test_bem_reduced_basis_is_checked_off_the_real_axis(monkeypatch):
    """Four moments a pole: the greedy loop reaches the full decomposition's history (1e−10,
    measured 2.6e−12) because it checks the residual on the frequency curve ``μ(iω)`` and
    deepens its poles there; checked on the real interval ``[G∞, G0]`` alone the same basis
    stops with its history 1.5e−8 off (measured), which the checks against the direct solves
    at three real moduli do not see."""
    import ridge.bem.modal as bm

    monkeypatch.setattr(bm, "DEPTH", 4)
    reduced, full, info, _ = _bem_reduced_and_full(BEM_SMALL)
    assert np.abs(reduced - full).max() < 1e-10 * np.abs(full).max(), info
    monkeypatch.setattr(bm, "frequency_candidates", lambda material: np.zeros(0))
    reduced, full, info, _ = _bem_reduced_and_full(BEM_SMALL)
    assert np.abs(reduced - full).max() > 1e-9 * np.abs(full).max(), info


def test_bem_modal_without_a_reduced_basis_decomposes_the_whole_pencil(monkeypatch):
    """A reduced basis that does not converge is no failure: every mode of the pencil
    instead, said in ``solver_info.time_method.basis``, and the history is the same."""
    import ridge.bem.modal as bm

    cfg = _cfg(BEM_SMALL, method="modal")
    reduced, info = _bem_history(cfg)
    assert info["time_method"]["basis"]["basis"] == "reduced", info["time_method"]
    monkeypatch.setattr(bm, "reduced_modes",
                        lambda *a: (None, {"basis": "reduced", "reason": "told to fail"}))
    full, info = _bem_history(cfg)
    tm = info["time_method"]
    assert tm["method"] == "modal" and tm["basis"]["basis"] == "full", tm
    assert tm["modes"] == tm["unknowns"]
    assert _rel(reduced, full) < 1e-10


def test_bem_decay_is_static_minus_growth_and_ends_are_direct_solves():
    """Through the driver: decay(t) + growth(t) = static at every snapshot, to 1e−10 of the
    static profile (round-off of the modal sums); the modal 0⁺ and t → ∞ states are the LU
    solves at G0 and G∞ to 1e−10 (the modes reproduce them to 9e−12, measured)."""
    import ridge

    runs = {}
    for case in ("static", "growth", "decay"):
        raw = {**json.loads(json.dumps(BEM_SMALL)), "case": case,
               "time": {"t_end": 0.5, "method": "modal"}}
        runs[case] = ridge.run(raw)
    static = runs["static"].profiles[math.inf]["uy"]
    for t in (0.0, 0.5):
        total = runs["growth"].profiles[t]["uy"] + runs["decay"].profiles[t]["uy"]
        assert np.max(np.abs(total - static)) < 1e-10 * np.max(np.abs(static))
    tm = runs["growth"].summary["solver_info"]["time_method"]
    assert tm["method"] == "modal" and tm["max_rel_diff_direct"] < 1e-10, tm

    from ridge.bem.modal import BemModal
    import scipy.linalg as sla

    cfg = _cfg(BEM_SMALL, method="modal")
    solver = BemModal(cfg, X, time_grid(cfg))
    system, mat = solver.base.system, cfg.material
    c = solver.history.coefficients(Case.GROWTH, [0.0, math.inf])
    modal = solver.history.modes.right @ c
    rhs = system.load(cfg.params.m, cfg.params.gamma)
    for k, mu in enumerate((mat.G0, mat.G_inf)):
        direct = sla.lu_solve(system.factor(mu), rhs)
        assert np.max(np.abs(modal[:, k] - direct)) < 1e-10 * np.max(np.abs(direct))


def test_bem_modal_against_the_exact_solution():
    """The paper's case: BEM modal vs the exact Fourier solution. What is left is the marker
    layout's error (5.1e−4 in u_y,max, ridge/verification/gate/bem.toml's 1e−3 bound), and the time error
    the stepped run adds (3.1e−5, the default grid's) is gone: modal and stepped differ by
    exactly the stepped run's time error, which tiny steps remove (test above)."""
    import ridge

    exact = ridge.run({"solver": "fourier", "time": {"t_end": 1.0},
                       "output": {"snapshots": [0.0, 1.0]}})
    modal = ridge.run({"solver": "bem", "time": {"t_end": 1.0, "method": "modal"},
                       "output": {"snapshots": [0.0, 1.0]}})
    step = ridge.run({"solver": "bem", "time": {"t_end": 1.0, "method": "step"},
                      "output": {"snapshots": [0.0, 1.0]}})
    e_modal = np.max(np.abs(modal.history["uy_max"] / exact.history["uy_max"] - 1))
    e_step = np.max(np.abs(step.history["uy_max"] / exact.history["uy_max"] - 1))
    time_error = np.max(np.abs(step.history["uy_max"] / modal.history["uy_max"] - 1))
    assert e_modal < 1e-3                          # the gate's BEM tolerance
    assert 1e-5 < time_error < 1e-4                # the default grid's (3.1e-5 measured)
    assert abs(e_step - e_modal) <= time_error * (1 + 1e-6)


# --- FEM -----------------------------------------------------------------------------------------
#: a small FEM case (1407 DOFs): the layer of L = 10 with a wide load on a coarse mesh
FEM_SMALL = {"solver": "fem", "geometry": {"L": 10.0}, "load": {"m": 1e-2},
             "mesh": {"h_min": 2e-3, "rate": 0.5, "h_max": 0.5, "tip_radius": 2e-2,
                      "tip_rate": 0.5},
             "output": {"snapshots": [0.0, 0.5], "fields": False}}


def _pin_mesh(table: dict) -> dict:
    """Every size of the mesh given, so static and time-dependent runs (and every material)
    share one mesh: where the mesh keys have physics-derived defaults (0: from m and the
    stiffest modulus, which differs between a static and a growth run), the load zone too."""
    import dataclasses

    from ridge.meshes.options import MeshOptions

    keys = {f.name for f in dataclasses.fields(MeshOptions)}
    extra = {"load_radius": 2e-2, "h_load": 2e-3}
    table.update({k: v for k, v in extra.items() if k in keys})
    return table


_pin_mesh(FEM_SMALL["mesh"])


def _fem_solver(cfg):
    from ridge.fem.modal import create as modal_create
    from ridge.fem.factory import create as step_create

    create = modal_create if cfg.time.method == "modal" else step_create
    return create(cfg, X, time_grid(cfg))


def _fem_history(cfg):
    solver = _fem_solver(cfg)
    return np.array([(t, p.uy[0], p.slope[1], p.slope[2]) for t, p in solver.run()]), solver.info


@pytest.mark.fem
def test_fem_modal_is_the_limit_of_tiny_steps():
    """Uniform steps ``Δ = 2e−4, 1e−4, 5e−5`` over the arm's relaxation (``t ≤ 0.02 = 20 τ``):
    the step error's observed order ``p`` (from the three) is at least the recursion's 2
    (measured 3.0: its creep-regime third order), and the Richardson limit
    ``s₃ + (s₃ − s₂)/(2^p − 1)`` equals the modal history to 1e−8 of each column's scale
    (measured 4e−10; the finest stepped run alone is 3.6e−7 off). Over longer windows the
    default-type grids converge onto the modal history too (measured on this case to
    t = 0.5: 1.6e−9 from the stepped run with 64x smaller steps) but too slowly for a test."""
    base = json.loads(json.dumps(FEM_SMALL))
    base["output"]["snapshots"] = [0.0, 0.02]

    def uniform(dt):
        return {"t_end": 0.02, "dt_first": dt, "dt_max": dt, "steps_per_block": 10 ** 6,
                "block_growth": 1.0}

    s = [_fem_history(_cfg(base, **uniform(dt)))[0] for dt in (2e-4, 1e-4, 5e-5)]
    # modal_rtol = 1e-10, not the default 1e-9: the bound is of the energy error, which the tip
    # dominates; with 8 moments a pole, a basis at 5.7e-10 left 1.1e-7 of the far-field slope
    # column's scale (250x below the tip's), one at 5.3e-12 passed (measured); with today's 12
    # the 3-pole basis meets 3.7e-13
    modal, info = _fem_history(_cfg(base, method="modal", modal_rtol=1e-10, **uniform(5e-5)))
    assert info["time_method"]["method"] == "modal", info["time_method"]
    a, b, c, m = s[0], s[1][::2], s[2][::4], modal[::4]     # the coarsest grid's times
    assert np.allclose(a[:, 0], c[:, 0], rtol=1e-12, atol=0) and np.array_equal(c[:, 0], m[:, 0])
    scale = np.abs(m[:, 1:]).max(axis=0)
    p = np.log2(np.abs(a[:, 1:] - b[:, 1:]).max(axis=0) / np.abs(b[:, 1:] - c[:, 1:]).max(axis=0))
    assert np.all(p > 2.0 - 0.1), p
    limit = c[:, 1:] + (c[:, 1:] - b[:, 1:]) / (2.0 ** p - 1.0)
    assert np.max(np.abs(limit - m[:, 1:]) / scale) < 1e-8
    assert np.max(np.abs(c[:, 1:] - m[:, 1:]) / scale) > 1e-8   # the stepped run alone is not


@pytest.mark.fem
def test_fem_modal_prony_and_ends_are_direct_solves():
    """A three-arm Prony layer: the modal 0⁺ and t → ∞ states equal the direct solves at G0 and
    G∞ to 1e−9 of the profile (measured 5e−14 and 2e−11); the modal history of the Prony layer is within the default grid's time
    error of the stepped one (≤ 1e−4: the stepped error at 32 steps a block)."""
    mat = {"model": "prony", "G": 0.1, "arms": PRONY3}
    cfg = _cfg(FEM_SMALL, material=mat, method="modal")
    solver = _fem_solver(cfg)
    assert solver.info["time_method"]["method"] == "modal", solver.info["time_method"]
    c = solver.history.coefficients(Case.GROWTH, [0.0, math.inf])
    uy = solver._mode_profiles["uy"] @ c
    # ∞: the static run of the same layer (its own solver, mesh and MUMPS factorisation)
    (_, relaxed), = _fem_solver(_cfg(FEM_SMALL, case="static", material=mat)).run()
    # 0⁺: a direct solve at G0 with the same matrices (a mesh made from the material's moduli
    # is the same only for the same material)
    from dolfinx import fem as dfem

    base = solver.base
    out = dfem.Function(base.W)
    base.solve_modulus(cfg.material.G0, base.F1, out)
    instant = base.sampler.sample(out.x.array)["uy"] * base.load_scale
    for k, direct in enumerate((instant, relaxed.uy)):
        assert np.max(np.abs(uy[:, k] - direct)) < 1e-9 * np.max(np.abs(direct)), k
    # the driver's hook for the relaxed height: the same state, from the modes
    assert np.max(np.abs(solver.relaxed().uy - relaxed.uy)) < 1e-9 * np.max(np.abs(relaxed.uy))
    modal = np.array([(t, p.uy[0], p.slope[1], p.slope[2]) for t, p in solver.run()])
    step, _ = _fem_history(_cfg(FEM_SMALL, material=mat))
    assert np.array_equal(step[:, 0], modal[:, 0])
    assert 1e-7 < _rel(step, modal) < 1e-4


@pytest.mark.fem
def test_fem_decay_is_static_minus_growth():
    """Through the driver, FEM modal: decay(t) + growth(t) = static (the direct solve at G∞) at
    every snapshot, to 1e−10 of the static profile (the modal relaxed state equals the direct
    solve to 2e−11, measured; the sum of the two modal histories is exact by construction)."""
    import ridge

    runs = {}
    for case in ("static", "growth", "decay"):
        raw = {**json.loads(json.dumps(FEM_SMALL)), "case": case,
               "time": {"t_end": 0.5, "method": "modal"}}
        runs[case] = ridge.run(raw)
    static = runs["static"].profiles[math.inf]["uy"]
    for t in (0.0, 0.5):
        total = runs["growth"].profiles[t]["uy"] + runs["decay"].profiles[t]["uy"]
        assert np.max(np.abs(total - static)) < 1e-10 * np.max(np.abs(static)), t
    assert runs["decay"].summary["solver_info"]["time_method"]["method"] == "modal"
    # the driver's relaxed height of a modal growth comes from its modes (no second solver):
    # the static run's, to the modal relaxed state's 2e-11 (bound 1e-9, modal_rtol)
    h_static = float(runs["static"].history["uy_max"][0])
    assert runs["growth"].summary["uy_max_relaxed"] == pytest.approx(h_static, rel=1e-9)


@pytest.mark.fem
def test_fem_falls_back_to_stepping_and_says_so(tmp_path):
    """A basis capped below what the tolerance needs: the run steps, summary.json says why, and
    the history is the stepped one exactly."""
    import ridge

    raw = {**json.loads(json.dumps(FEM_SMALL)), "time": {"t_end": 0.05, "method": "step"}}
    raw["output"]["snapshots"] = [0.0, 0.05]
    step = ridge.run(raw)
    raw["time"].update(method="modal", modal_max_basis=8)
    fell = ridge.run(raw)
    tm = fell.summary["solver_info"]["time_method"]
    assert tm["method"] == "step" and "modal_max_basis = 8" in tm["fallback"], tm
    assert any("fell back to stepping" in w for w in fell.summary["warnings"])
    for col in ("uy_max", "slope_at_0.01"):
        assert np.array_equal(fell.history[col], step.history[col])
    # a modal run has no marching state (no checkpoints); its fallback checkpoints as stepping
    raw["time"]["modal_max_basis"] = 160
    modal = _fem_solver(parse_config(raw))
    assert modal.info["time_method"]["method"] == "modal" and not hasattr(modal, "state")
    raw["time"]["modal_max_basis"] = 8
    assert callable(getattr(_fem_solver(parse_config(raw)), "state", None))


@pytest.mark.fem
def test_fem_error_bound_bounds_the_true_error():
    """The residual bound of :meth:`ridge.fem.modal.ReducedBasis.error_bound` against the true error
    from a direct solve, on a basis deliberately short (the two end poles only, errors
    far above round-off), at every greedy candidate: with ``μ_lo ≤ μ`` the
    factorised modulus below, ``A(μ_lo) ⪯ A(μ) ⪯ (μ/μ_lo) A(μ_lo)`` on the divergence-free
    space (``S_t ⪰ 0``), so ``true ≤ bound ≤ √(μ/μ_lo) · true``: both sides are identities that
    a wrong residual, a wrong factorisation or a wrong norm break (the 1e−9 slack: round-off
    of ``‖e‖`` at these sizes)."""
    from ridge.time.modal import greedy_candidates

    from ridge.fem.modal import ReducedBasis
    from dolfinx import fem as dfem
    from ridge.fem.compat import petsc_vec

    cfg = _cfg(FEM_SMALL)
    fem = _fem_solver(cfg)                        # the stepping solver: its matrices only
    mat = cfg.material
    basis = ReducedBasis(fem, 4)
    for mu in (mat.G0, mat.G_inf):
        basis.add_pole(mu, basis.direct(mu))
    basis.commit()
    Kr, Sr, fr = basis.reduced()
    modes = decompose(Kr, Sr, symmetric=True)
    cand = greedy_candidates(basis.poles, 4)
    # every bound first, from the G∞ factorisation (the loosest case, μ/μ_lo up to 590)
    bounds = [basis.error_bound(mu, modes.solve(mu, fr)) for mu in cand]
    assert all(basis.below(mu).mu == mat.G_inf for mu in cand)
    checked = 0
    for mu, bound in list(zip(cand, bounds))[1::3]:
        y = modes.solve(mu, fr)
        x = basis.direct(mu)                      # factorises at μ: after the bounds
        red = dfem.Function(fem.W)
        basis.combine(y, red)
        e = petsc_vec(x).copy()
        e.axpy(-1.0, petsc_vec(red))
        e.pointwiseMult(e, basis._umask)
        tmp = e.duplicate()
        fem.A_base.mult(e, tmp)
        energy = e.dot(tmp)
        fem.K.mult(e, tmp)
        energy += mu * e.dot(tmp)
        true = math.sqrt(energy / float(y @ fr))
        # measured: true 1.0e-4 to 9.7e-3, bound / true 1.05 (μ = 0.29) to 2.6 (μ = 34.6)
        assert 1e-7 < true, (mu, true)            # far above round-off (~1e-11): a real error
        assert true <= bound * (1 + 1e-9), (mu, true, bound)
        assert bound <= math.sqrt(mu / mat.G_inf) * true * (1 + 1e-9), (mu, true, bound)
        checked += 1
    assert checked == 4
    basis.destroy()


@pytest.mark.fem
def test_fem_modal_is_accepted_at_the_defaults_with_few_factorisations():
    """The paper's growth case at the default mesh and ``[time]`` settings: the modal basis
    meets the default ``modal_rtol`` (no fallback), its 0⁺ and relaxed states are the direct
    solves to ``modal_rtol``, and each pole is factorised once: the solver's factorisation
    count equals the poles, and the poles are at most ``2 + ⌈log₁₀(b₀/rtol)/2⌉``. Derivation:
    the two end poles are needed anyway (``0⁺``, relaxed) and leave the bound ``b₀``; each
    greedy pole with 8 or more moments cut the largest bound by at least 100 (measured: 1.2e4,
    115, 905 with 8; 6e6 with ``DEPTH = 12``), so ``⌈log₁₀(b₀/rtol)/2⌉`` more reach ``rtol``
    (measured: b₀ = 4.9e−4, 3 poles in all against that bound's 5; the earlier fixed levels
    made 9 at level 0 alone and 27 to be accepted, so re-adding levels fails here)."""
    cfg = parse_config({"solver": "fem", "case": "growth", "time": {"method": "modal"},
                        "output": {"fields": False}})
    solver = _fem_solver(cfg)
    tm = solver.info["time_method"]
    rtol = cfg.time.modal_rtol
    assert tm["method"] == "modal" and "fallback" not in tm, tm.get("fallback")
    assert tm["error_estimate"] <= rtol
    assert max(tm["rel_error_vs_direct_at_0plus"], tm["rel_error_vs_direct_at_inf"]) <= rtol
    b0 = tm["rounds"][0]["max_rel_energy_error_bound"]
    assert b0 > rtol                              # the two ends alone are not enough here
    assert solver.info["factorisations"] == tm["factorised_moduli"]
    assert tm["factorised_moduli"] <= 2 + math.ceil(math.log10(b0 / rtol) / 2), tm["moduli"]


@pytest.mark.fem
def test_fem_modal_below_the_round_off_floor_steps_and_says_so():
    """``modal_rtol = 1e−13``, below the bound's round-off floor (~1e−11): the greedy build
    stops as soon as two poles do not halve the bound (with 8 moments a pole and no such rule
    it factorised 40 moduli, one new vector each, until the basis cap), falls back to stepping
    and names the floor it stalled at; the floor itself lies in (1e−13, 1e−9] (measured
    3.7e−13 then 8.5e−13 here, 4 poles; 1.1e−11 and 1.8e−11 on the default and the 1e−6
    frontier meshes)."""
    cfg = _cfg(FEM_SMALL, method="modal", modal_rtol=1e-13)
    solver = _fem_solver(cfg)
    tm = solver.info["time_method"]
    assert tm["method"] == "step" and "stalls at" in tm["fallback"], tm.get("fallback")
    assert 1e-13 < tm["error_estimate"] <= 1e-9
    rounds = tm["rounds"]
    assert rounds[-1]["basis"] < cfg.time.modal_max_basis
    # stopped within two poles of the floor: the last bound is not below half the earlier ones
    b = [r["max_rel_energy_error_bound"] for r in rounds]
    assert b[-1] > 0.5 * min(b[-3:-1]) or rounds[-1]["basis"] == rounds[-2]["basis"]
    assert tm["factorised_moduli"] <= 10, tm["moduli"]   # measured 4 (6 with 8 moments)


def _cli_env():
    return dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
                OMPI_MCA_rmaps_base_oversubscribe="1", OMP_NUM_THREADS="1")


FEM_CLI = ["--set", 'solver="fem"', "--set", "geometry.L=10", "--set", "load.m=1e-2",
           "--set", "mesh.h_min=2e-3", "--set", "mesh.rate=0.5", "--set", "mesh.tip_radius=0",
           "--set", "time.t_end=0.5", "--set", "output.snapshots=[0.0, 0.5]",
           "--set", 'time.method="modal"']


@pytest.mark.mpi
@pytest.mark.fem
def test_fem_modal_serial_equals_two_ranks(tmp_path):
    """``ridge run`` serially and under ``mpirun -n 2``: histories that agree to the modal
    tolerance, 1e−8 of each column's scale. Round-off differs between
    partitions (MUMPS, PETSc's reductions; 1e−9 of the field scale for stepping,
    tests/test_fem_mpi.py), so the vectors dropped as dependent differ and so do the two
    bases, each within the tolerance of the exact discrete history."""
    mpirun = shutil.which("mpirun")
    assert mpirun is not None, "mpirun not found (OpenMPI comes with python3-dolfinx)"
    out = {}
    for n in (1, 2):
        d = tmp_path / f"np{n}"
        cmd = [RIDGE, "run", str(ROOT / "configs" / "growth.toml"), "--out", str(d), *FEM_CLI]
        if n > 1:
            cmd = [mpirun, "-n", "2", *cmd]
        proc = subprocess.run(cmd, cwd=ROOT, env=_cli_env(), capture_output=True, text=True,
                              timeout=600)
        assert proc.returncode == 0, proc.stderr[-2000:]
        from ridge.api import Result
        out[n] = Result.load(d)
    tm = [out[n].summary["solver_info"]["time_method"] for n in (1, 2)]
    assert tm[0]["method"] == tm[1]["method"] == "modal", tm
    # the vectors dropped as dependent (new part below DROP = 1e-12 of their norm) are decided
    # by round-off, which the partition changes: the bases may differ by a few such vectors
    # round-off decides which snapshot vectors are dropped, so the bases may differ: each must
    # meet [time] modal_rtol (the default, 1e-9) on its own
    assert all(t["error_estimate"] <= 1e-9 for t in tm), tm
    assert out[2].summary["mpi_ranks"] == 2
    for col in ("uy_max", "slope_at_0.01", "ux_max"):
        a, b = out[1].history[col], out[2].history[col]
        # measured: u_y,max 4.5e-12, slope(0.01) 1.3e-9 (the two bases' own difference)
        assert np.max(np.abs(a - b)) <= 1e-8 * np.max(np.abs(a)), col
    assert (tmp_path / "np2" / "fields").is_dir()   # fields at the snapshots, from rank 0


# --- refusals ------------------------------------------------------------------------------------
def _one_line_exit2(args):
    from test_rundir import one_error_line

    proc = subprocess.run([RIDGE, "run", *args], cwd=ROOT, env=_cli_env(), capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    return one_error_line(proc.stderr, "[time] method")


@pytest.mark.parametrize("extra, words", [
    (["--set", 'solver="fourier"'], ["fourier", "closed form"]),
    (["--set", 'solver="bem"', "--set", 'bem.method="history"'], ["[bem] method", "history"]),
    (["--set", 'solver="fem"', "--set", 'fem.kinematics="finite"'], ["kinematics", "linear"]),
])
def test_modal_refused_where_it_cannot_apply(tmp_path, extra, words):
    """One line naming the key, exit 2, nothing written into the output folder."""
    out = tmp_path / "out"
    line = _one_line_exit2([str(ROOT / "configs" / "growth.toml"), "--out", str(out), "--set",
                            'time.method="modal"', *extra])
    for w in words:
        assert w in line, line
    assert not out.exists() or not any(p.name != ".ridge.lock" for p in out.iterdir())


def test_modal_needs_a_load_fixed_in_space():
    """The check reads "load fixed in space" (:attr:`ridge.problem.loads.Load.fixed_in_space`): a load
    on a moving path (issue 13's, which the load reach table refuses for every solver today,
    so built here past the parser) or a case outside static/growth/decay is refused in one
    line."""
    from ridge.problem.loads import LoadSettings

    cfg = parse_config({"solver": "bem", "time": {"method": "modal"}})
    assert load_fixed_in_space(cfg)
    check_applicable(cfg)                        # growth with the paper's line: accepted
    moving = cfg.replace(loading=LoadSettings(velocity=0.1))
    assert moving.load.moving
    assert not load_fixed_in_space(moving)
    with pytest.raises(ConfigError, match=r"\[time\] method = \"modal\": needs a load fixed"):
        check_applicable(moving)
    other = SimpleNamespace(case=SimpleNamespace(value="moving"))
    assert not load_fixed_in_space(other)


@pytest.mark.parametrize("raw, method, why", [
    ({"solver": "fem"}, "modal", None),
    ({"solver": "bem"}, "modal", None),
    ({"solver": "fem", "case": "decay"}, "modal", None),
    ({"solver": "fem", "case": "static"}, "step", "static"),
    ({"solver": "fourier"}, "step", "no modal form"),
    ({"solver": "fem", "fem": {"kinematics": "finite"}}, "step", "kinematics"),
    ({"solver": "bem", "bem": {"method": "history"}}, "step", "[bem] method"),
    ({"solver": "fem", "time": {"method": "step"}}, "step", None),
], ids=["fem", "bem", "decay", "static", "fourier", "finite", "bem-history", "asked-step"])
def test_auto_is_modal_exactly_where_modal_applies(raw, method, why):
    """``[time] method = "auto"`` (the default) resolves once, in ``ridge.runner.solvers.time_method``:
    modal for a growth or decay history of a fixed load by a solver with a modal form that its
    settings allow, stepping (with the reason) everywhere else — where an explicit ``"modal"``
    is refused in one line (test above). A wrong answer here either loses the modal method's
    zero time error or sends a run the modal method cannot carry into it."""
    from ridge.runner.solvers import time_method

    cfg = parse_config({"case": "growth", **raw})
    got, reason = time_method(cfg)
    assert got == method
    assert (reason is None) == (why is None) and (why is None or why in reason), reason


def test_auto_steps_a_moving_line():
    from ridge.problem.loads import LoadSettings
    from ridge.runner.solvers import time_method

    cfg = parse_config({"solver": "fem"})
    got, reason = time_method(cfg.replace(loading=LoadSettings(velocity=0.1)))
    assert got == "step" and "moves" in reason


@pytest.mark.fem
def test_fem_batched_projections_are_the_one_by_one_basis(monkeypatch):
    """``ReducedBasis.BATCH``: a commit's projections onto the divergence-free space made
    together (one MUMPS solve with many right-hand sides per factorisation, then the group
    orthonormalised again) against one by one as each vector comes: the same history to 1e−10
    of each column's scale, the same back-substitution count, and both at the bound's round-off
    floor — 3 poles, bound below 1e−11 (measured 6.6e−13; projecting only the vectors that
    orthogonalisation shrank below a tenth had left 3.8e−10 here, and the 1e−10 of the
    tiny-steps test above then fell back to stepping)."""
    import ridge.fem.modal as fm

    cfg = _cfg(FEM_SMALL, method="modal")
    hist, info = _fem_history(cfg)
    monkeypatch.setattr(fm.ReducedBasis, "BATCH", False)
    single, info_1 = _fem_history(cfg)
    tm, tm_1 = info["time_method"], info_1["time_method"]
    assert tm["method"] == tm_1["method"] == "modal"
    assert tm["projected_vectors"] == tm["basis_size"] == tm_1["projected_vectors"]
    assert tm["back_substitutions"] == tm_1["back_substitutions"]
    for t in (tm, tm_1):
        assert t["factorised_moduli"] == 3 and t["error_estimate"] < 1e-11, t["error_estimate"]
    scale = np.abs(single[:, 1:]).max(axis=0)
    assert np.max(np.abs(hist[:, 1:] - single[:, 1:]) / scale) < 1e-10


@pytest.mark.fem
def test_fem_and_bem_at_their_defaults_agree_to_1e_5_over_the_paper_growth():
    """Issue 17's gate where no exact solution exists is FEM against BEM: at their defaults
    (``[time] method = "auto"``: both modal, no time error; the P3 mesh with its
    elastocapillary zone, the quadratic BEM) the paper's growth histories of ``u_y,max`` and
    of the slope at 1e−2 agree within 1e−5 at every one of the 488 times (measured 2.8e−6 /
    1.8e−7), and each is within 5e−6 of the exact solution (2.5e−6 / 1.2e−6 FEM, 5.5e−7 /
    1.1e−6 BEM). Stepped, both carried the default grid's 3e−5 time error."""
    import ridge

    base = {"case": "growth", "output": {"fields": False}}
    runs = {s: ridge.run({**base, "solver": s}) for s in ("fourier", "fem", "bem")}
    for s in ("fem", "bem"):
        assert runs[s].summary["solver_info"]["time_method"]["method"] == "modal"
    for col in ("uy_max", "slope_at_0.01"):
        f, b, e = (runs[s].history[col] for s in ("fem", "bem", "fourier"))
        assert len(f) == len(b) == len(e) == 488
        assert np.max(np.abs(f / b - 1)) < 1e-5, col
        assert np.max(np.abs(f / e - 1)) < 5e-6 and np.max(np.abs(b / e - 1)) < 5e-6, col


def test_bad_method_is_one_line():
    with pytest.raises(ConfigError, match=r"\[time\] method = 'implicit': must be one of auto, step, modal"):
        parse_config({"time": {"method": "implicit"}})


@pytest.mark.parametrize("solver", ["bem", "fem"])
def test_modal_carries_what_the_stepper_carries_a_tilted_drop_under_unequal_tension(solver):
    """A θ = 60° drop with γSL/γSV = 0.8 (docs/theory/drops.md): the top feels the liquid's load
    plus the tension's jump forces. Modal must equal stepping up to the stepped run's time
    error (≈ 0.032/steps_per_block² ≈ 3e−5 on the default grid, measured 2.6e−5): a modal
    pencil fed the liquid's load alone was 6 % off in u_y at the lines (found at merge time)."""
    from ridge.runner.driver import sample_points

    raw = {"solver": solver, "geometry": {"L": 10.0}, "material": {"G": 0.3},
           "load": {"m": 1e-2, "theta": 60.0, "drop_R": 1.0},
           "surface": {"gamma_inside": 0.8}, "output": {"snapshots": [0.0, 0.2], "fields": False}}
    if solver == "bem":
        raw["bem"] = {"ends": 10, "base": 40, "top": 240}
    else:
        raw["mesh"] = {"h_min": 2e-3, "rate": 0.3, "h_max": 0.5}
    runs = {}
    for method in ("step", "modal"):
        cfg = parse_config({**raw, "time": {"t_end": 0.2, "method": method}})
        x = np.array([-1.0, 1.0])
        if solver == "bem":
            from ridge.bem.factory import create as step_create
            from ridge.bem.modal import create as modal_create
        else:
            from ridge.fem.factory import create as step_create
            from ridge.fem.modal import create as modal_create
        create = modal_create if method == "modal" else step_create
        runs[method] = np.array([np.concatenate([p.uy, p.ux]) for _, p in
                                 create(cfg, x, time_grid(cfg)).run()])
    s, m = runs["step"], runs["modal"]
    assert np.max(np.abs(s - m)) / np.abs(s).max() < 2e-4, np.max(np.abs(s - m)) / np.abs(s).max()


@pytest.mark.fem
def test_fem_ends_check_allows_the_direct_solves_own_round_off(tmp_path):
    """The modal 0⁺ / relaxed states are checked against direct solves that are exact only to
    their own round-off, which moves with the platform: Debian 13 (PETSc 3.22) put the relaxed
    state at G = 1e−3 1.3e−9 from its direct solve, and the fixed ``modal_rtol = 1e−9`` made the
    run step (test_reach). Here another MUMPS ordering (PORD) is that platform: the relaxed
    state differs by 1.0e−9 with the direct solve's round-off (one refinement step,
    :meth:`ridge.fem.modal.ReducedBasis.round_off`) 6.0e−10, measured; the default ordering gives
    2.1e−10 / 3.7e−10. With ``modal_rtol = 7e−10`` (the energy bound, 1.6e−10, meets it) the
    run must stay modal — it stepped when the check ignored the round-off — and the summary
    records both numbers, the difference within modal_rtol + round-off."""
    import ridge

    res = ridge.run({"case": "growth", "solver": "fem", "material": {"G": 1e-3},
                     "geometry": {"L": 200.0}, "fem": {"mumps_ordering": "pord"},
                     "time": {"t_end": 0.2, "dt_first": 0.01, "steps_per_block": 2,
                              "modal_rtol": 7e-10},
                     "output": {"snapshots": [0.0, 0.2], "fields": False}})
    tm = res.summary["solver_info"]["time_method"]
    assert tm["method"] == "modal", tm.get("fallback")
    floor, diff = tm["direct_round_off_at_inf"], tm["rel_error_vs_direct_at_inf"]
    assert 1e-12 < floor and diff <= 7e-10 + floor, (diff, floor)
