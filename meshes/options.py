"""The ``[mesh]`` section: the graded triangulation of the layer (no gmsh/dolfinx import here).

Element size law (distance ``d`` to the contact point ``(0, 0)``)::

    h(d) = min(h_min + tip_rate · d, h_max)                                  d ≤ tip_radius
    h(d) = min(h_min + tip_rate · tip_radius + rate · (d − tip_radius), h_max)   d > tip_radius

so sizes grow geometrically, by a factor ``≈ 1 + rate`` from one element to the next, from
``h_min`` at the contact point to the cap ``h_max`` in the bulk. Inside ``tip_radius`` (default
``1e−3``, ten load widths) the growth may be faster: there the field is the Gaussian-smoothed
Neumann cone, resolved by ``h_min``, while the error of ``u_y,max`` and of the slope at
``1e−2`` at ``0⁺`` comes from the grading on ``1e−2 ≲ d ≲ 1`` (measured: ``tip_rate = 0.4``
inside ``1e−3`` leaves both unchanged and removes 17 % of the DOFs). ``tip_radius = 0`` gives
the single law ``min(h_min + rate·d, h_max)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ridge.schema import POSITIVE, ConfigError, Range, setting

__all__ = ["MeshOptions", "check_against_load"]


@dataclass(frozen=True)
class MeshOptions:
    """The ``[mesh]`` section."""

    h_min: float = setting(2e-5, "element size at the contact point (0, 0)",
                           range=Range(1e-12, 1.0, open_hi=True))
    rate: float = setting(0.2, "size growth with distance: h = min(h_min + rate*d, h_max)",
                          range=POSITIVE)
    h_max: float = setting(0.5, "largest element size (bulk of the layer)",
                           range=Range(0.0, 1.0, open_lo=True))
    tip_rate: float = setting(0.4, "size growth inside tip_radius", range=POSITIVE)
    tip_radius: float = setting(1e-3, "radius of the tip zone graded at tip_rate (0: none)",
                                range=Range(0.0, 0.5))
    algorithm: str = setting("delaunay", "gmsh 2D algorithm", choices=("delaunay", "frontal", "meshadapt"))
    cache: bool = setting(True, "reuse meshes/cache/<hash>.msh built with the same parameters")
    export_xdmf: bool = setting(True, "also write the cached mesh as XDMF (meshio) for ParaView")

    def __post_init__(self):
        for key in ("rate", "tip_rate"):
            if getattr(self, key) > 2.0:
                raise ConfigError(f"[mesh] {key} = {getattr(self, key):g}: must be in (0, 2] "
                                  "(larger rates give degenerate triangles)")
        if self.h_min >= self.h_max:
            raise ConfigError(f"[mesh] h_min = {self.h_min:g}: must be in (0, h_max) = "
                              f"(0, {self.h_max:g})")

    def size(self, d):
        """Target element size at distance ``d`` from the contact point."""
        if d <= self.tip_radius:
            return min(self.h_min + self.tip_rate * d, self.h_max)
        return min(self.h_min + self.tip_rate * self.tip_radius
                   + self.rate * (d - self.tip_radius), self.h_max)

    def key(self, L: float) -> dict:
        """Everything the mesh depends on (the cache key)."""
        return {"L": float(L), "h_min": self.h_min, "rate": self.rate, "h_max": self.h_max,
                "tip_rate": self.tip_rate, "tip_radius": self.tip_radius,
                "algorithm": self.algorithm}


def check_against_load(options: MeshOptions, m: float, L: float) -> list[str]:
    """Cross-checks with the problem (before gmsh runs): errors raise, doubts are returned.

    - ``h_min ≥ m``: the Gaussian load of width ``m`` cannot be resolved at all -> error;
    - ``h_min > m/5``: under-resolved load (the tip height and slope lose accuracy) -> warning;
    - ``h_max ≥ L/4``: too few elements along the layer -> error.
    """
    if options.h_min >= m:
        raise ConfigError(f"[mesh] h_min = {options.h_min:g}: must be in (0, m) = (0, {m:g}) "
                          f"to resolve the load (recommended <= m/5 = {m / 5:g})")
    if options.h_max >= L / 4:
        raise ConfigError(f"[mesh] h_max = {options.h_max:g}: must be in (h_min, L/4) = "
                          f"({options.h_min:g}, {L / 4:g})")
    out = []
    if options.h_min > m / 5:
        out.append(f"[mesh] h_min = {options.h_min:g} > m/5 = {m / 5:g}: the load is resolved by "
                   "fewer than ~10 elements; tip height and slope lose accuracy")
    if not math.isfinite(options.size(L)):
        raise ConfigError("[mesh] size law is not finite")
    return out
