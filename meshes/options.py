"""The ``[mesh]`` section: the graded triangulation of the layer (no gmsh/dolfinx import here).

Element size law (distance ``d`` to the contact point ``(0, 0)``; ``R_l = load_radius``,
``R_t = tip_radius``)::

    h(d) = min(h_min + tip_rate · d, h_load)                                d ≤ R_l
    h(d) = h(R_l) + tip_rate · (d − R_l)                                    R_l < d ≤ R_t
    h(d) = h(R_t) + ec_rate · (d − R_t)                                     R_t < d ≤ R_e
    h(d) = h(R_e) + rate · (d − R_e)                                        d > R_e

capped at ``h_max`` (``R_t ≤ R_l``: no tip zone; ``R_e = ec_radius ≤ R_t``: no elastocapillary
zone). The elastocapillary zone grades the transition around ``ℓ = γs/(2 G_max)``, where the
slope turns from Neumann's cone to the logarithmic far field, finer than the far field
(issue 17: the slope at ``x = 2ℓ`` needs ``h ≲ 0.16 d`` there). By default
``h_min = h_load``: uniform over the Gaussian load, then sizes growing geometrically, by a
factor ``≈ 1 + rate`` from one element to the next, to the cap ``h_max`` in the bulk. Between ``R_l`` and ``R_t`` the field is
the Gaussian-smoothed Neumann cone and may be graded faster. A smaller explicit ``h_min``
(Fig 4d's 1e−9) grades up to ``h_load`` inside the load zone instead of filling it.

Every number defaults to ``0``, meaning *from the physics*: :meth:`MeshOptions.resolved`
fills them from the load width ``m``, the smallest elastocapillary length of the run
``ℓ = γs/(2 G_max)`` and the element degree (:mod:`ridge.meshes.defaults`); a number set in the
config is kept as it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import trapezoid

from ridge.problem.schema import POSITIVE, ConfigError, number, Range, setting

from .defaults import AUTO_KEYS, SIZES, physics_sizes

__all__ = ["MeshOptions", "check_against_load", "AUTO_KEYS"]



@dataclass(frozen=True)
class MeshOptions:
    """The ``[mesh]`` section."""

    h_min: float = setting(0.0, "element size over the load (|d| <= load_radius); 0: from "
                           "the physics, m/a_k (ridge.meshes.defaults)",
                           range=Range(0.0, 1.0, open_hi=True))
    rate: float = setting(0.0, "size growth with distance beyond ec_radius; 0: from the "
                          "physics (per degree)", range=Range(0.0, 2.0))
    h_max: float = setting(0.0, "largest element size (bulk of the layer); 0: from the "
                           "physics (per degree, a fraction of H)", range=Range(0.0, 1.0))
    tip_rate: float = setting(0.0, "size growth between load_radius and tip_radius; 0: from "
                              "the physics", range=Range(0.0, 2.0))
    tip_radius: float = setting(0.0, "outer radius of the tip zone graded at tip_rate; 0: from "
                                "the physics, a fraction of the elastocapillary length "
                                "1/(2 G_max)", range=Range(0.0, 0.5))
    ec_rate: float = setting(0.0, "size growth between tip_radius and ec_radius (the "
                             "elastocapillary zone); 0: from the physics, or = rate when rate "
                             "is given", range=Range(0.0, 2.0))
    ec_radius: float = setting(0.0, "outer radius of the elastocapillary zone graded at "
                               "ec_rate; 0: from the physics, a multiple of 1/(2 G_max)",
                               range=Range(0.0, 0.5))
    load_radius: float = setting(0.0, "radius of the load zone, where sizes stay <= h_load; "
                                 "0: from the physics, a multiple of m",
                                 range=Range(0.0, 0.5))
    h_load: float = setting(0.0, "largest element size in the load zone; 0: from the physics, "
                            "m/a_k (then h_min = h_load: uniform)",
                            range=Range(0.0, 1.0, open_hi=True))
    algorithm: str = setting("delaunay", "gmsh 2D algorithm", choices=("delaunay", "frontal", "meshadapt"))
    cache: bool = setting(True, "reuse a cached mesh built with the same parameters (ridge.meshes.builder.CACHE_DIR)")
    export_xdmf: bool = setting(True, "also write the cached mesh as XDMF (meshio) for ParaView")
    refine_segment: tuple[float, ...] = setting(
        (0.0, 0.0), "[a, b] on the top: sizes grow with the distance to this segment instead of "
        "to the contact point (a moving line's path; derived from the path by ridge.fem.moving)")
    top_h: float = setting(0.0, "thickness of the first of the structured layers under the "
                           "top over |x| <= top_extent (a drained poroelastic top's boundary "
                           "layer sqrt(D t) at the first step: about sqrt(D dt_first)/3); 0: none",
                           range=Range(0.0, 0.01))
    top_rate: float = setting(0.4, "the layers' thicknesses grow by 1 + top_rate from one to the "
                              "next, and the sizes under the layered strip by top_rate with depth",
                              range=Range(0.05, 1.0))
    top_depth: float = setting(0.25, "depth of the layered strip (the boundary layer at "
                               "t ~ top_depth^2 D; the bulk under it is graded with depth)",
                               range=Range(0.01, 0.9))
    top_extent: float = setting(10.0, "half-width of the layered strip, |x| <= top_extent "
                                "(must end inside the layer, < L/2)", range=POSITIVE)
    top_spread: float = setting(0.1, "growth of the strip's column width with |x|: width "
                                "top_h + top_rate top_depth + top_spread |x|, or the tip's "
                                "grading where finer", range=Range(0.0, 1.0))
    max_cells: int = setting(100000, "refuse a mesh whose cell count, estimated from the size "
                             "law before gmsh runs, exceeds this (gmsh takes 42 s for the 17k "
                             "cells of L = 2000, superlinearly more for longer layers)",
                             range=Range(1, 10**9))

    def __post_init__(self):
        for key in ("rate", "tip_rate", "ec_rate"):
            if getattr(self, key) > 2.0:
                raise ConfigError(f"[mesh] {key} = {number(getattr(self, key))}: must be in (0, 2] "
                                  "(larger rates give degenerate triangles)")
        seg = self.refine_segment
        if len(seg) != 2 or not seg[0] <= seg[1]:
            raise ConfigError(f"[mesh] refine_segment = {list(seg)}: must be [a, b] with a <= b")
        if 0.0 < self.h_min < 1e-12:
            raise ConfigError(f"[mesh] h_min = {number(self.h_min)}: must be 0 (from the physics) or "
                              "in [1e-12, 1)")

        # with h_max from the physics: below the smallest default h_max (any degree)
        h_max = self.h_max or min(c["h_max"] for c in SIZES.values())
        if self.h_min and self.h_min >= h_max:
            raise ConfigError(f"[mesh] h_min = {number(self.h_min)}: must be in (0, h_max) = "
                              f"(0, {number(h_max)})")

    @property
    def is_resolved(self) -> bool:
        return all(getattr(self, k) > 0 for k in AUTO_KEYS)

    def resolved(self, m: float, G_max: float, degree: int = 2,
                 L: float = math.inf, stepped: bool = False) -> "MeshOptions":
        """These options with every ``0`` of :data:`AUTO_KEYS` replaced by its physics-based
        value (:func:`ridge.meshes.defaults.physics_sizes`); explicit numbers are kept. ``G_max``: the
        stiffest modulus the run solves with (``G`` static, ``G + Σ G_i`` at ``0⁺``);
        ``stepped``: the law for a history marched in steps (``ridge.meshes.defaults.STEPPED``)."""
        import dataclasses


        auto = physics_sizes(m=m, G_max=G_max, degree=degree, L=L, stepped=stepped)
        values = {k: getattr(self, k) or auto[k] for k in AUTO_KEYS}
        if not self.h_load:  # never coarser in the load zone than an explicit h_min
            values["h_load"] = max(values["h_load"], values["h_min"])
        if not self.ec_rate and self.rate:  # an explicit far grading: no finer zone inside it
            values["ec_rate"] = self.rate
        if not self.h_min:
            values["h_min"] = values["h_load"]
        if values["h_min"] >= values["h_max"]:
            raise ConfigError(f"[mesh] h_min = {number(values['h_min'])}: must be in (0, h_max) = "
                              f"(0, {number(values['h_max'])})")
        return dataclasses.replace(self, **values)

    def _need_resolved(self):
        if not self.is_resolved:
            raise ValueError("MeshOptions: size law not resolved (call .resolved(m, G_max, "
                             "degree) first): " + ", ".join(k for k in AUTO_KEYS
                                                            if not getattr(self, k)))

    def _knots(self):
        """The zone radii ``R_l ≤ R_t ≤ R_e`` and the sizes there (before the cap)."""
        r_l = self.load_radius
        r_t = max(self.tip_radius, r_l)
        r_e = max(self.ec_radius, r_t)
        h_l = min(self.h_min + self.tip_rate * r_l, self.h_load)
        h_t = h_l + self.tip_rate * (r_t - r_l)
        return r_l, r_t, r_e, h_l, h_t, h_t + self.ec_rate * (r_e - r_t)

    def size(self, d):
        """Target element size at distance ``d`` from the contact point (module docstring)."""
        self._need_resolved()
        r_l, r_t, r_e, h_l, h_t, h_e = self._knots()
        if d <= r_l:
            return min(self.h_min + self.tip_rate * d, self.h_load, self.h_max)
        if d <= r_t:
            return min(h_l + self.tip_rate * (d - r_l), self.h_max)
        if d <= r_e:
            return min(h_t + self.ec_rate * (d - r_t), self.h_max)
        return min(h_e + self.rate * (d - r_e), self.h_max)

    def sizes(self, d: np.ndarray) -> np.ndarray:
        """:meth:`size` at every entry of the array ``d`` (the same four zones, vectorised)."""
        self._need_resolved()
        d = np.asarray(d, dtype=float)
        r_l, r_t, r_e, h_l, h_t, h_e = self._knots()
        load = np.minimum(np.minimum(self.h_min + self.tip_rate * d, self.h_load), self.h_max)
        tip = np.minimum(h_l + self.tip_rate * (d - r_l), self.h_max)
        ec = np.minimum(h_t + self.ec_rate * (d - r_t), self.h_max)
        far = np.minimum(h_e + self.rate * (d - r_e), self.h_max)
        return np.where(d <= r_l, load, np.where(d <= r_t, tip, np.where(d <= r_e, ec, far)))

    def top_layers(self) -> np.ndarray:
        """Depths of the layered strip's lines below the top, ``y_1 < … < y_n = top_depth``:
        thicknesses ``top_h (1 + top_rate)^j`` (a geometric series), scaled so that the
        last line is at ``top_depth`` (by a factor within ``(1 + top_rate)^{±1/2}``)."""
        r = 1.0 + self.top_rate
        n = max(1, round(math.log1p(self.top_rate * self.top_depth / self.top_h) / math.log(r)))
        y = self.top_h * (r ** np.arange(1, n + 1) - 1.0) / self.top_rate
        return y * (self.top_depth / y[-1])

    def top_size(self, x: float, y: float) -> float:
        """The size the layered strip asks for at ``(x, y)`` (``inf`` without one, or beyond
        ``|x| > top_extent``): ``top_h + top_rate max(−y, top_depth) + top_spread |x|`` — on
        the top it sets the strip's column widths (the tip's grading is finer near the contact
        points), under the strip the bulk graded with depth."""
        if not self.top_h or abs(x) > self.top_extent + 1e-9:
            return math.inf
        return self.top_h + self.top_rate * max(abs(y), self.top_depth) + self.top_spread * abs(x)

    def distance(self, x: float, y: float) -> float:
        """Distance of ``(x, y)`` to the refined segment ``[a, b] × {0}`` (the contact point
        when ``a = b = 0``)."""
        a, b = self.refine_segment
        return math.hypot(max(a - x, 0.0, x - b), y)

    def estimated_cells(self, L: float) -> float:
        """Triangles gmsh will make for the layer of length ``L``: ``∫_Ω dA / (√3 h(d)²/4)``
        (equilateral triangles of side ``h``), by the trapezoidal rule on a grid graded from
        ``h_min/10`` to ``L/2`` and ``1``. Measured against gmsh: 0.83–1.13 of its count
        (``tests/test_reach.py``)."""
        self._need_resolved()
        x = np.concatenate([[0.0], np.geomspace(self.h_min / 10, 0.5 * L, 400)])
        y = np.concatenate([[0.0], np.geomspace(self.h_min / 10, 1.0, 200)])
        X, Y = np.meshgrid(x, y, indexing="ij")
        h = self.sizes(np.hypot(X, Y))
        if self.top_h:  # the bulk under the layered strip graded with depth (top_size)
            under = (X <= self.top_extent) & (Y >= self.top_depth)
            h = np.where(under, np.minimum(h, self.top_h + self.top_rate * Y + self.top_spread * X), h)
        inv_area = 4.0 / (math.sqrt(3.0) * h ** 2)
        if self.top_h:  # the strip itself is counted below, column by column
            inv_area[(X <= self.top_extent) & (Y < self.top_depth)] = 0.0
        # scipy's trapezoid (scipy 1.6+): numpy renamed its trapz in 2.0 and removed it in 2.4
        ends = 2.0 * float(trapezoid(trapezoid(inv_area, y, axis=1), x))  # both halves
        a, b = self.refine_segment   # the strip above the segment: sizes depend on y alone
        out = ends + (b - a) * float(trapezoid(inv_area[0], y))
        if self.top_h:   # columns × layers × 2 triangles
            widths = np.minimum(h[x <= self.top_extent, 0], self.top_h + self.top_rate * self.top_depth
                                + self.top_spread * x[x <= self.top_extent])
            cols = 2.0 * float(trapezoid(1.0 / widths, x[x <= self.top_extent]))   # both sides
            out += 2.0 * len(self.top_layers()) * cols
        return out

    def key(self, L: float) -> dict:
        """Everything the mesh depends on (the cache key)."""
        self._need_resolved()
        key = {"L": float(L), "h_min": self.h_min, "rate": self.rate, "h_max": self.h_max,
               "tip_rate": self.tip_rate, "tip_radius": self.tip_radius,
               "algorithm": self.algorithm}
        key["load_radius"], key["h_load"] = self.load_radius, self.h_load
        if self.ec_rate != self.rate and self.ec_radius > max(self.tip_radius, self.load_radius):
            key["ec_rate"], key["ec_radius"] = self.ec_rate, self.ec_radius   # a fourth zone
        if any(self.refine_segment):  # the moving line's path (fem/moving.py)
            key["refine_segment"] = list(self.refine_segment)
        if self.top_h:  # a top layer (a poroelastic layer's drained boundary layer)
            key["top_strip"] = [self.top_h, self.top_rate, self.top_depth, self.top_extent, self.top_spread]
        return key


def check_against_load(options: MeshOptions, m: float, L: float, degree: int = 2) -> list[str]:
    """Cross-checks with the problem (before gmsh runs): errors raise, doubts are returned.

    ``options`` must be resolved (:meth:`MeshOptions.resolved`).

    - ``h_min ≥ m``: the Gaussian load of width ``m`` cannot be resolved at all -> error;
    - ``h_min > m/a_k`` (``a_k`` of the degree, :data:`ridge.meshes.defaults.SIZES`: 5 for P2, 3
      for P3): under-resolved load (the tip height and slope lose accuracy) -> warning;
    - ``h_max ≥ L/4``: too few elements along the layer -> error;
    - a layered strip (``top_h > 0``) reaching the ends, ``top_extent ≥ L/2`` -> error;
    - more cells than ``max_cells``, estimated from the size law -> error (a long layer
      otherwise meshes for hours with no output: ``L = 1e5`` ran over 15 minutes).
    """
    options._need_resolved()
    if options.h_min >= m:
        raise ConfigError(f"[mesh] h_min = {number(options.h_min)}: must be in (0, m) = (0, {number(m)}) "
                          f"to resolve the load (recommended <= m/5 = {number(m / 5)})")
    if options.h_max >= L / 4:
        raise ConfigError(f"[mesh] h_max = {number(options.h_max)}: must be in (h_min, L/4) = "
                          f"({number(options.h_min)}, {number(L / 4)})")
    if options.top_h and options.top_extent >= L / 2:
        raise ConfigError(f"[mesh] top_extent = {number(options.top_extent)}: the layered strip "
                          f"must end inside the layer, in (0, L/2) = (0, {number(L / 2)})")
    out = []

    a = SIZES.get(degree, SIZES[2])["a"]
    if options.h_min > m / a:
        out.append(f"[mesh] h_min = {options.h_min:g} > m/{a:g} = {m / a:g}: the load is "
                   f"resolved by fewer elements than the P{degree} default; tip height and "
                   "slope lose accuracy")
    if not math.isfinite(options.size(L)):
        raise ConfigError("[mesh] size law is not finite")
    cells = options.estimated_cells(L)
    if cells > options.max_cells:
        raise ConfigError(f"[geometry] L = {number(L)}: the mesh would have about {cells:.2g} cells "
                          f"(estimated from the [mesh] size law), more than [mesh] max_cells = "
                          f"{options.max_cells}; raise max_cells or coarsen h_max")
    return out
