"""The exact Fourier solution as a solver (``solver = "fourier"``).

Surface fields of the infinitely long layer (docs/theory/exact.md), from ``û_y(k, t)`` of
:class:`ridge.exact.layer.ModalResponse` and the Filon rule of :mod:`ridge.exact.quadrature`:

    u_y(x)   =  (1/π) ∫₀^∞ û_y cos kx dk          ∂u_y/∂x = −(1/π) ∫₀^∞ k û_y sin kx dk
    u_x(x)   = −(1/π) ∫₀^∞ R û_y sin kx dk        ∂u_x/∂x = −(1/π) ∫₀^∞ k R û_y cos kx dk

Time (docs/theory/materials.md): each mode's step response in closed form for the Zener and Prony
materials, by numerical inverse Laplace transform of ``1/(s (c μ(s) + k²))`` for any ``μ(s)``
(the power law; ``[fourier] time = "talbot"`` forces it for every model), or the arms' time
recursion (``time = "recursion"``).

Every field at every time is one product of a fixed weight matrix with the modal amplitudes.
The finite length ``L`` does not enter (it sets only the extent of the sampled profile).
"""

from __future__ import annotations

import math
import time as _time
from typing import Iterator

import numpy as np

from ridge.runner.config import RunConfig
from ridge.problem.loads import Load, build_load
from ridge.problem.observables import Profile
from ridge.problem.parameters import Case, Parameters
from ridge.time.timegrid import TimeGrid

from .kernel2 import LoadedLayer
from .layer import ModalResponse
from .options import FourierOptions
from .quadrature import PanelRule, panel_edges

__all__ = ["FourierLayer", "FourierSolver", "create"]


def _even_normal_load_hat(load: Load | None, k: np.ndarray, params: Parameters) -> np.ndarray:
    """``t̂_y(k)`` of a mirror-symmetric normal load (real and even: the cosine transforms
    below); the paper's line ``Γ e^{−k²m²/4}`` when ``load`` is None."""
    load = build_load(params.gamma, params.m) if load is None else load
    tx, ty = load.traction_hat(k)
    if not load.mirror_symmetric or np.any(tx != 0):
        raise ValueError("the Fourier layer of exact/solver.py carries mirror-symmetric normal "
                         "loads only (ridge.problem.loads.LOAD_REACH)")
    return ty.real.copy()


class FourierLayer:
    """Exact surface fields of the infinite layer for one set of parameters."""

    def __init__(self, params: Parameters, options: FourierOptions | None = None, order: int = 2,
                 material=None, load: Load | None = None):
        self.params, self.order = params, order
        self.options = options = options or FourierOptions()
        edges = panel_edges(options.k_first, options.cutoff / params.m, options.panels_per_decade)
        self.rule = PanelRule(edges, options.nodes_per_panel)
        k = self.rule.k
        self.modes = ModalResponse(params, k, material, talbot_nodes=options.talbot_nodes,
                                   talbot=(options.time == "talbot"))
        self.load_hat = _even_normal_load_hat(load, k, params)  # f̂ = Γ e^{−k²m²/4} (one line)

    def amplitude(self, case: Case, times=None, grid: TimeGrid | None = None) -> np.ndarray:
        """``û_y(k_j, t)``, shape ``(n_k, n_t)``: closed form at ``times``, or the recursion on
        ``grid`` (then the times are ``grid.times``)."""
        case = Case(case)
        modes = self.modes
        if case is Case.STATIC:
            n_t = 1 if times is None else len(np.atleast_1d(times))
            A = np.repeat(modes.Ainf[:, None], n_t, axis=1)
        elif self.options.time == "recursion":
            if grid is None:
                raise ValueError("[fourier] time = 'recursion' needs a time grid")
            A = modes.recursion_response(grid, decay=(case is Case.DECAY), order=self.order)
        else:
            step = modes.step_response(times)
            A = step if case is Case.GROWTH else modes.Ainf[:, None] - step
        return self.load_hat[:, None] * A

    def amplitude_x(self, case: Case, F: np.ndarray, times=None) -> np.ndarray:
        """``û_x/i`` of the amplitudes ``F = û_y`` (:meth:`amplitude`): ``R F`` for a modulus
        times the incompressible kernel; a material with its own layer response has its own
        history of ``u_x`` (:meth:`ridge.exact.layer.ModalResponse.x_step_response`)."""
        modes = self.modes
        if modes.compliance is None:
            return modes.R[:, None] * F
        case = Case(case)
        if case is Case.STATIC:
            A = np.repeat(modes.Axinf[:, None], F.shape[1], axis=1)
        else:
            step = modes.x_step_response(times)
            A = step if case is Case.GROWTH else modes.Axinf[:, None] - step
        return self.load_hat[:, None] * A

    def fields(self, case: Case, times=None, x=(0.0,), grid: TimeGrid | None = None) -> dict:
        """``ux, uy, slope, dux`` at ``x`` for each time: arrays of shape ``(n_t, len(x))``."""
        x = np.asarray(x, dtype=float)
        xa, inverse = np.unique(np.abs(x), return_inverse=True)
        Wc, Ws = self.rule.weights(xa)
        F = self.amplitude(case, times, grid)
        k, R = self.modes.k, self.modes.R
        uy = (Wc @ F) / math.pi
        slope = -(Ws @ (k[:, None] * F)) / math.pi
        if self.modes.compliance is None:
            ux = -(Ws @ (R[:, None] * F)) / math.pi
            dux = -(Wc @ ((k * R)[:, None] * F)) / math.pi
        else:
            Fx = self.amplitude_x(case, F, times)
            ux = -(Ws @ Fx) / math.pi
            dux = -(Wc @ (k[:, None] * Fx)) / math.pi
        sign = np.sign(x)
        return {  # u_y, ∂u_x/∂x even in x; u_x, ∂u_y/∂x odd
            "uy": uy[inverse].T, "dux": dux[inverse].T,
            "slope": (slope[inverse] * sign[:, None]).T, "ux": (ux[inverse] * sign[:, None]).T,
        }


class FourierSolver:
    def __init__(self, config: RunConfig, x: np.ndarray, grid: TimeGrid | None):
        self.config, self.x, self.grid = config, np.asarray(x, dtype=float), grid
        opts = config.section("fourier")
        # any fixed load (docs/theory/drops.md): the full 2×2 kernel. It gives the paper's line
        # FourierLayer's numbers (tests/test_drops_exact.py), but its odd fields at x = 0 are
        # +0.0 where FourierLayer writes −0.0: the paper's line keeps FourierLayer, so its
        # files stay byte for byte
        tension = config.tension
        if config.load.axisymmetric:  # a sessile drop: Hankel transforms (exact/axisymmetric.py)
            from .axisymmetric import AxisymmetricLayer
            self.layer = AxisymmetricLayer(config.params, config.load, opts,
                                           order=config.time.order, material=config.material)
        elif tension.stiff:  # a Shuttleworth surface (uniform: ridge.runner.config refuses else)
            from .shuttleworth import StiffSurfaceLayer
            self.layer = StiffSurfaceLayer(config.params, config.load, tension.inside,
                                           tension.stiffness, opts, material=config.material,
                                           order=config.time.order)
            self.info = {"method": "exact Fourier solution of the infinitely long layer (Filon "
                         "quadrature), 2x2 solve per mode with the surface stiffness",
                         "modes": self.layer.rule.size, "time": opts.time,
                         "time_method": ("recursion of the arms" if opts.time == "recursion"
                                         else f"Talbot inversion, {opts.talbot_nodes} nodes")}
            return
        elif config.load.single_vertical_line:
            self.layer = FourierLayer(config.params, opts, order=config.time.order,
                                      material=config.material, load=config.load)
        else:
            self.layer = LoadedLayer(config.params, config.load, opts, order=config.time.order,
                                     material=config.material)
        modes = self.layer.modes
        self.info = {"method": ("exact Hankel-transform solution of the infinite axisymmetric layer "
                                "(Filon quadrature)" if config.load.axisymmetric else
                                "exact Fourier solution of the infinitely long layer (Filon quadrature)"),
                     "modes": self.layer.rule.size, "time": opts.time,
                     "time_method": ("recursion of the arms" if opts.time == "recursion" else
                                     f"Talbot inversion, {opts.talbot_nodes} nodes" if modes.talbot
                                     else "closed-form modal sum")}

    def state(self) -> dict:
        """Nothing to carry: every time is computed from the closed form (or the recursion)."""
        return {}

    def run(self, start: dict | None = None) -> Iterator[tuple[float, Profile]]:
        """All times at once; after ``start`` (a checkpoint) only the steps past ``start["step"]``."""
        t0 = _time.perf_counter()
        first = 0 if start is None else int(start["step"]) + 1
        case = self.config.case
        if case is Case.STATIC:
            times = np.array([math.inf])
        else:
            times = self.grid.times
        # growth: t = ∞ in the same call (the quadrature weights, most of its cost, set up once),
        # for the driver's late-time rate (relaxed()); the recursion has no t = ∞ on its grid
        beside = (case is Case.GROWTH and self.config.section("fourier").time != "recursion"
                  and not np.isinf(times[-1]))
        f = self.layer.fields(case, np.append(times, math.inf) if beside else times, self.x,
                              self.grid)
        if beside:
            self._relaxed = Profile(self.x, f["ux"][-1], f["uy"][-1], f["slope"][-1],
                                    f["dux"][-1])
        self.info["solve_seconds"] = _time.perf_counter() - t0
        for i, t in enumerate(times):
            if i < first:
                continue
            yield float(t), Profile(self.x, f["ux"][i], f["uy"][i], f["slope"][i], f["dux"][i])

    def relaxed(self) -> Profile | None:
        """The relaxed (``t → ∞``) profile of a growth run, computed beside its history (the
        hook of ``ridge.runner.driver._rescaled``, which otherwise sets up a second solver:
        0.48 s of the axisymmetric drop's 1.5 s run); ``None`` before :meth:`run` or for the
        recursion."""
        return getattr(self, "_relaxed", None)


def create(config: RunConfig, x: np.ndarray, grid: TimeGrid | None, fields_dir=None) -> FourierSolver:
    if config.case is Case.DRIVEN:  # the line moves by itself (ridge.exact.driven)
        from .driven import DrivenFourierSolver
        return DrivenFourierSolver(config, x, grid)
    if config.case is Case.MOVING:  # a moving load: its own closed form (ridge.exact.moving)
        from .moving import MovingFourierSolver
        return MovingFourierSolver(config, x, grid)
    return FourierSolver(config, x, grid)
