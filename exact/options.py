"""The ``[fourier]`` section: quadrature controls of the exact solution."""

from __future__ import annotations

from dataclasses import dataclass

from ridge.schema import Range, setting

__all__ = ["FourierOptions"]


@dataclass(frozen=True)
class FourierOptions:
    panels_per_decade: int = setting(10, "Filon panels per decade of k", range=Range(1, 200))
    nodes_per_panel: int = setting(10, "interpolation (Gauss–Legendre) nodes per panel",
                                   range=Range(2, 24))
    k_first: float = setting(1e-2, "end of the first panel [0, k_first]",
                             range=Range(1e-8, 1.0, open_lo=True))
    cutoff: float = setting(13.0, "k_max = cutoff/m; the load transform is exp(-cutoff²/4) there",
                            range=Range(4.0, 40.0))
    time: str = setting("exact", "exact: the closed-form modal history; recursion: the "
                        "time-discrete Zener recursion of the FEM/BEM on the run's time grid "
                        "(isolates their time error)", choices=("exact", "recursion"))
