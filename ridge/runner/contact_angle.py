"""The apparent contact angle of a drop: three static solves and the equilibrium condition of
:mod:`ridge.problem.wetting` (docs/theory/axisymmetric.md, "The apparent contact angle").

    from ridge.runner.contact_angle import apparent
    apparent({"geometry": {"axisymmetric": True}, "load": {"drop_R": 0.5}})["theta_apparent"]

Any solver that carries the drop's config (``fourier`` for a uniform solid tension, ``fem``
for ``[surface] gamma_inside ≠ 1`` too, plane-strain drops as well as axisymmetric ones) gives
the slope of the top at the line, ``∂u_z/∂r`` at ``r = R``, in the static (relaxed) layer for
the liquid angles :data:`ridge.problem.wetting.FIT_ANGLES`; the slope law through them and
equation (1) give the angle.
"""

from __future__ import annotations

import math

import numpy as np

from ridge.problem.schema import ConfigError, merge_tables
from ridge.problem.wetting import FIT_ANGLES, apparent_angle, neumann_angle, slope_law, young_angle

from .config import parse_config
from .solvers import close, create_solver

__all__ = ["slope_at_line", "apparent"]


def slope_at_line(raw: dict, theta: float) -> float:
    """``∂u_z/∂r`` at the line ``r = R`` of the static drop ``raw`` with the liquid at ``theta``
    degrees."""
    cfg = parse_config(merge_tables(raw, {"case": "static", "load": {"theta": float(theta)},
                                    "output": {"fields": False}}))
    R = cfg.loading.drop_R
    if not R:
        raise ConfigError("[load] drop_R = 0: the apparent angle is a drop's (allowed: drop_R > 0)")
    solver = create_solver(cfg, np.array([R]), None)
    try:
        (_, profile), = list(solver.run())
    finally:
        close(solver)
    return float(profile.slope[profile.at(R)])


def apparent(raw: dict) -> dict:
    """Young's, the apparent and the small-drop (Neumann) angle of the drop ``raw`` (degrees),
    the slope law ``(a, b, c)``, the slope at the line at the apparent angle and the largest
    misfit of the law at a fourth angle (linearity: round-off)."""
    cfg = parse_config(merge_tables(raw, {"case": "static"}))
    gamma, inside = cfg.params.gamma, cfg.tension.inside
    theta_y = young_angle(gamma, inside)
    law = slope_law({t: slope_at_line(raw, t) for t in FIT_ANGLES})
    theta = apparent_angle(gamma, inside, law)
    check = 100.0   # a fourth solve: the law is exact (the load is linear in sin θ, cos θ)
    misfit = abs(slope_at_line(raw, check) - law(check))
    return {"theta_young": theta_y, "theta_apparent": theta,
            "theta_neumann": neumann_angle(gamma, inside),
            "slope_at_line": law(theta), "a": law.a, "b": law.b, "c": law.c,
            "law_misfit": misfit, "law_scale": max(abs(law.a), abs(law.b), abs(law.c), math.ulp(1.0))}
