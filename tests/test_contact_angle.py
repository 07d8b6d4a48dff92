"""The apparent contact angle of a drop (ridge.problem.wetting, ridge.runner.contact_angle;
docs/theory/axisymmetric.md, "The apparent contact angle")."""

import math

import numpy as np
import pytest

from ridge.problem.schema import ConfigError
from ridge.problem.wetting import SlopeLaw, apparent_angle, neumann_angle, slope_law, young_angle
from ridge.runner.contact_angle import apparent


def drop(G, R, solver="fourier", **extra):
    return {"solver": solver, "geometry": {"axisymmetric": True, "L": max(50.0, 2 * R + 24.0)},
            "material": {"G": G}, "load": {"drop_R": R}, **extra}


def full_neumann(gamma):
    """Neumann's triangle of γ, γSV = γSL = 1 with a flat dry side, not linearised: the liquid's
    angle to the horizontal (independent of ridge.problem.wetting)."""
    psi = 2.0 * math.acos(gamma / 2.0)            # between the two solid tensions
    t_sv = np.array([1.0, 0.0])
    t_sl = np.array([math.cos(psi), -math.sin(psi)])
    t_lv = -(t_sv + t_sl) / gamma
    return math.degrees(math.atan2(t_lv[1], -t_lv[0]))


def test_young_angle_and_its_refusal():
    assert young_angle(0.2, 0.9) == pytest.approx(60.0, abs=1e-12)
    assert young_angle(0.2, 1.0) == 90.0
    with pytest.raises(ConfigError, match=r"gamma_inside = 1.5 .*allowed: gamma_inside in \(0.8, 1.2\)"):
        young_angle(0.2, 1.5)


def test_small_drop_limit_is_neumanns_triangle_linearised():
    """(1) with the membrane's slope is Neumann's triangle to the linear theory's order: the
    difference from the full triangle falls as γ³ (observed order from γ = 0.2, 0.1, 0.05)."""
    diffs = [abs(neumann_angle(g, 1.0) - full_neumann(g)) for g in (0.2, 0.1, 0.05)]
    orders = [math.log2(a / b) for a, b in zip(diffs, diffs[1:])]
    assert all(2.9 < p < 3.1 for p in orders), orders
    assert diffs[0] < 0.07   # degrees, at the paper's γ = 0.2


def test_the_slope_law_through_three_angles_and_the_root():
    law = slope_law({60.0: 0.03, 80.0: 0.05, 120.0: 0.04})
    for t, s in ((60.0, 0.03), (80.0, 0.05), (120.0, 0.04)):
        assert law(t) == pytest.approx(s, abs=1e-15)
    theta = apparent_angle(0.2, 0.9, law)
    th = math.radians(theta)
    assert 0.2 * math.cos(th) - 0.2 * math.sin(th) * law(theta) == pytest.approx(0.1, abs=1e-14)


def test_a_slope_beyond_the_linear_theory_is_refused():
    with pytest.raises(ConfigError, match=r"\[load\] gamma = 1.5: .*slope at the line is 0.75 .*allowed \|slope\| < 0.5"):
        apparent_angle(1.5, 1.0, SlopeLaw(0.75, 0.0, 0.0))


def test_a_single_line_has_no_apparent_angle():
    with pytest.raises(ConfigError, match=r"drop_R = 0"):
        apparent({"geometry": {"axisymmetric": False}})


def test_exact_angle_goes_from_neumann_to_young():
    """Exact solution, G H/γs = 1: a drop of R = 0.01 H is within 2 % of the small-drop angle
    (measured progress 0.986), and large drops approach Young's as 1/R (observed order 1.00
    between R = 30 and 100 H; results/axisymmetric/contact_angle.csv); the slope law is exact
    (its misfit at a fourth angle is round-off)."""
    small = apparent(drop(1.0, 0.01))
    psi = (small["theta_apparent"] - 90.0) / (small["theta_neumann"] - 90.0)
    assert 0.98 < psi < 1.0
    assert small["law_misfit"] < 1e-12 * small["law_scale"]
    big = [apparent(drop(1.0, R, fourier={"k_first": 1.0 / (2 * R + 24)}))["theta_apparent"]
           for R in (30.0, 100.0)]
    order = math.log((90.0 - big[0]) / (90.0 - big[1])) / math.log(100.0 / 30.0)
    assert 0.95 < order < 1.05 and 0 < 90.0 - big[1] < 0.05


fem = pytest.importorskip("dolfinx")


@pytest.mark.fem
def test_fem_angle_equals_the_exact_one():
    """Uniform tension, G = 1, R = 1: the FEM's apparent angle within 1e-4° of the exact one
    (measured 9e-6°: the FEM's slope at the line is within 5e-6 relative of the exact,
    results/axisymmetric/fem_vs_exact.csv)."""
    e = apparent(drop(1.0, 1.0))["theta_apparent"]
    f = apparent(drop(1.0, 1.0, "fem"))
    assert abs(f["theta_apparent"] - e) < 1e-4
    assert f["law_misfit"] < 1e-9   # the FEM's law: one mesh for every angle


@pytest.mark.fem
def test_fem_unequal_tensions_from_neumann_to_young():
    """γSL = 0.9 (Young's 60°), only the FEM carries it: a drop of R = 0.05 H on G = 1 is within
    10 % of the small-drop angle (measured progress 0.958), one of R = 10 H within 5 % of
    Young's (measured 0.022)."""
    out = {R: apparent(drop(1.0, R, "fem", surface={"gamma_inside": 0.9})) for R in (0.05, 10.0)}
    for R, lo, hi in ((0.05, 0.9, 1.0), (10.0, 0.0, 0.05)):
        r = out[R]
        assert r["theta_young"] == pytest.approx(60.0)
        psi = (r["theta_apparent"] - 60.0) / (r["theta_neumann"] - 60.0)
        assert lo < psi < hi, (R, psi)


def test_a_plane_drop_bem_against_exact():
    """(1) holds for a plane drop too (its length, area and pressure γ sin θ/R): the BEM's angle
    for R = 1 on G = 1 within 1e-3° of the exact one (measured 1.7e-4°: the BEM's slope at the
    line)."""
    raw = {"load": {"drop_R": 1.0}, "material": {"G": 1.0}}
    e = apparent({**raw, "solver": "fourier"})["theta_apparent"]
    b = apparent({**raw, "solver": "bem"})["theta_apparent"]
    assert 85.0 < e < 90.0 and abs(b - e) < 1e-3


def test_the_committed_angles_are_todays():
    """results/axisymmetric/contact_angle.csv (scripts/bench_contact_angle.py) against today's
    exact solution at three of its drops, to the table's ten digits: a change of the solver, the
    load or the angle's equation that moves the published angles fails here."""
    import csv
    from pathlib import Path

    table = Path(__file__).resolve().parent.parent / "results" / "axisymmetric" / "contact_angle.csv"
    rows = list(csv.DictReader(table.read_text().splitlines()))
    picks = [r for r in rows if (float(r["G"]), round(float(r["R"]), 6)) in
             {(1.0, 0.01), (0.01, 10.0), (100.0, 1.0)}]
    assert len(picks) == 3
    for r in picks:
        G, R = float(r["G"]), float(r["R"])
        raw = drop(G, R, fourier={"k_first": min(0.01, 1.0 / max(50.0, 2 * R + 24.0))})
        assert apparent(raw)["theta_apparent"] == pytest.approx(float(r["theta_apparent"]), rel=1e-9)
