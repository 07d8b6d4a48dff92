"""The apparent contact angle of a drop on the layer it deforms (docs/theory/axisymmetric.md).

A run takes the liquid's angle ``θ`` as an input; a real drop chooses it. Its free energy at
fixed volume ``V`` (units ``γSV = 1``; the drop a spherical cap of contact radius ``R`` and angle
``θ`` to the horizontal, its base at the height ``h(R)`` of the deformed top ``h = u_z``)::

    F = γ A_LV(R, V_cap) + (γSL − γSV) π R² + E_solid[h],   V_cap = V − ∫_0^R 2π r (h(R) − h(r)) dr

(``E_solid``: the layer's elastic energy and its linearised surface energy). Its variation in
``h`` is the load every run applies — the ring ``γ sin θ`` up and the cap's Laplace pressure
``2γ sin θ / R`` down (``∂A_LV/∂V_cap = 2 sin θ / R``). Its variation in ``R`` with ``h`` held
(the envelope theorem: ``h`` is at its equilibrium), with ``δA_LV = 2πR cos θ δR + (2 sin θ/R)
δV_cap`` and ``δV_cap = −π R² h'(R) δR``::

    γ cos θ − γ sin θ · φ = γSV − γSL,        φ = ∂u_z/∂r at r = R                    (1)

Young's law relative to the solid's slope ``φ`` at the line (``cos(θ + φ) ≈ cos θ − φ sin θ``):
the macroscopic angle ``θ`` (to the far top, the horizontal) is Young's ``θ_Y``,
``γ cos θ_Y = γSV − γSL``, rotated by ``−φ``. ``φ`` is the slope at the centre of the line's
Gaussian, where the kink of the tip (±``γ sin θ/(2γs)``, the solid tension's share) cancels:
what is left is the tilt of the ground the line stands on — the cap's depression, the
ring's own curvature. A large drop (``R ≫ γs/G``) stands on flat ground: Young. A small one
on a layer that answers with its tension alone (``R ≪ γs/G``: a membrane under the tension
``γSL`` inside, ``γSV`` outside) has ``γs ∇²h = p`` under the cap and a flat top outside (the
ring and the pressure carry equal and opposite forces), so ``φ = γ sin θ / (2 γs)`` with ``γs``
the tension at the line; (1) is then Neumann's triangle of ``γ``, ``γSV``, ``γSL`` with a flat
dry side, linearised (small solid slopes, ``γ ≪ γs``: the linear theory's domain), e.g.
``θ_N = 90° − γ/(2γs)`` rad for equal tensions (``γ = 0.2``: the full triangle 84.26°, the root of (1)
84.32°). This is the transition of Lubbers et al., *J. Fluid Mech.* 747, R1 (2014),
DOI 10.1017/jfm.2014.152, in the linear model of the project.

By linearity the slope is ``φ(θ) = a sin θ + b cos θ + c`` (the vertical load, the radial ring
``γ cos θ``, and — with ``γSL ≠ γSV`` — the tangential line force ``γSV − γSL`` that does not
depend on ``θ``): three solves give ``a, b, c`` (:func:`slope_law`), and (1) is a scalar
equation in ``θ`` (:func:`apparent_angle`). No solver is imported here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ridge.problem.schema import ConfigError, number

__all__ = ["young_angle", "neumann_angle", "SlopeLaw", "slope_law", "apparent_angle",
           "FIT_ANGLES"]

#: the liquid angles (degrees) of the three solves that give ``φ(θ) = a sin θ + b cos θ + c``
#: (not 90°: a solver may mesh a load without a radial part differently — the FEM does —
#: and the law must come from one discretisation)
FIT_ANGLES = (60.0, 80.0, 120.0)


def young_angle(gamma: float, gamma_inside: float) -> float:
    """Young's angle in degrees, ``γ cos θ_Y = γSV − γSL`` (``γSV = 1``, ``γSL = gamma_inside``);
    one line naming both keys when no angle satisfies it."""
    c = (1.0 - gamma_inside) / gamma
    if not -1.0 < c < 1.0:
        raise ConfigError(f"[surface] gamma_inside = {number(gamma_inside)} with [load] gamma = "
                          f"{number(gamma)}: Young's cos θ = (1 − gamma_inside)/gamma = {c:.3g} "
                          f"is outside (−1, 1) (the drop spreads or dewets); allowed: "
                          f"gamma_inside in ({number(1 - gamma)}, {number(1 + gamma)})")
    return math.degrees(math.acos(c))


@dataclass(frozen=True)
class SlopeLaw:
    """``φ(θ) = a sin θ + b cos θ + c``, the solid's slope at the line against the liquid's angle."""

    a: float
    b: float
    c: float

    def __call__(self, theta_deg: float) -> float:
        th = math.radians(theta_deg)
        return self.a * math.sin(th) + self.b * math.cos(th) + self.c


def slope_law(slopes: dict[float, float]) -> SlopeLaw:
    """The law through the slopes at the line measured at three angles (degrees -> slope)."""
    if len(slopes) != 3:
        raise ValueError(f"slope_law: three angles needed, got {sorted(slopes)}")
    th = np.radians(sorted(slopes))
    A = np.column_stack([np.sin(th), np.cos(th), np.ones(3)])
    a, b, c = np.linalg.solve(A, [slopes[t] for t in sorted(slopes)])
    return SlopeLaw(float(a), float(b), float(c))


def apparent_angle(gamma: float, gamma_inside: float, law: SlopeLaw) -> float:
    """The angle (degrees) in which the drop is in equilibrium on the layer: the root of (1),
    ``γ cos θ − γ sin θ φ(θ) = 1 − gamma_inside`` in ``(0°, 180°)``, bracketed around Young's
    angle (the linear theory's correction is a small rotation, ``|φ| ≪ 1``; a slope of order one
    is outside it and refused)."""
    theta_y = young_angle(gamma, gamma_inside)

    def residual(deg):
        th = math.radians(deg)
        return gamma * math.cos(th) - gamma * math.sin(th) * law(deg) - (1.0 - gamma_inside)

    phi = law(theta_y)
    if not abs(phi) < 0.5:
        raise ConfigError(f"[load] gamma = {number(gamma)}: the solid's slope at the line is "
                          f"{phi:.3g} at Young's angle, beyond the linear theory's small slopes "
                          "(allowed |slope| < 0.5: a smaller gamma or a stiffer layer)")
    width = 2.0 * math.degrees(abs(phi)) + 1.0
    lo, hi = max(theta_y - width, 1e-6), min(theta_y + width, 180.0 - 1e-6)
    return float(brentq(residual, lo, hi, xtol=1e-13, rtol=4 * np.finfo(float).eps))


def neumann_angle(gamma: float, gamma_inside: float) -> float:
    """The small-drop limit of :func:`apparent_angle` (degrees): the layer a membrane, the slope
    at the line ``φ = γ sin θ/(2 γs)`` with ``γs = (1 + gamma_inside)/2``, the tension at the
    centre of the line's smoothed step (``ridge.problem.surface``)."""
    tension = 0.5 * (1.0 + gamma_inside)
    return apparent_angle(gamma, gamma_inside, SlopeLaw(gamma / (2.0 * tension), 0.0, 0.0))
