"""The benchmark suite's cases: named canonical problems of soft wetting, each a ridge config
(``solver = "fourier"``: the exact solution is the reference) or a one-line reason why the
suite has no reference for it (issue 26; docs/suite/index.md).

One definition per case, read by everything: ``ridge suite`` (:mod:`ridge.suite.build`), the
reference generator (``scripts/make_suite.py``), the book pages (``docs/suite/*.md``, generated
by :func:`ridge.suite.build.page`), the sensitivity study (``scripts/bench_suite.py``) and the
tests. The parameters are the paper's (Karpitschka et al., *Nat. Commun.* 6, 7891 (2015), DOI
10.1038/ncomms8891: ``G = 0.1, G1 = 100, γ = 0.2, m = 1e-4``) or the moving line's
(configs/moving.toml) unless the case is about another one; every history is short (``t ≤ 1``)
so that a reference is generated in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ridge.problem.schema import merge_tables

__all__ = ["SuiteCase", "CASES", "REFINED", "case", "names"]

PAPER = {"material": {"G": 0.1, "G1": 100.0}, "load": {"gamma": 0.2, "m": 1e-4},
         "geometry": {"L": 50.0}}
MOVING = {"material": {"G": 0.3, "G1": 30.0}, "load": {"gamma": 0.2, "m": 1e-3},
          "geometry": {"L": 50.0}}
SHORT = {"time": {"t_end": 1.0}, "output": {"snapshots": [0.0, 0.1, 1.0]}}
#: the moving transient's line-frame amplitude oscillates in k (phase k v t): the default Filon
#: panels give 6 digits at v t = 1 (4 on the stick–slip path), 40 panels per decade and 16
#: nodes give 11 (measured against 80 and 20)
MOVING_QUADRATURE = {"panels_per_decade": 40, "nodes_per_panel": 16}
MOVING_REFINED = {"panels_per_decade": 80, "nodes_per_panel": 20}
#: the stick–slip path's slopes far from the line (x = ±1) keep 7 digits at MOVING_QUADRATURE
#: (1.1e-8 against MOVING_REFINED): its reference is made at MOVING_REFINED, bounded by this
STICK_SLIP_REFINED = {"panels_per_decade": 160, "nodes_per_panel": 24}
#: the finite-strain references' meshes: the base with a load zone
#: (ridge.meshes.defaults.finite_reference_base), refined 2x and 4x (each size and grading
#: divided; 14k, 56k and about 220k DOFs at m = 1e-2; the three 40 s for the moderate case and
#: 215 s for de Pascalis's on the quiet machine)
FINITE_LEVELS = (1.0, 2.0, 4.0)
#: the refined twin of a reference run (its error bound, ridge.suite.build): twice the default
#: panels per decade, 16 nodes per panel, the wavenumber cutoff 16/m
REFINED = {"panels_per_decade": 20, "nodes_per_panel": 16, "cutoff": 16.0}


@dataclass(frozen=True)
class SuiteCase:
    name: str
    title: str
    checks: str                     #: what it checks, one phrase (the suite's table)
    models: str                     #: what it models (the book page)
    hard: str                       #: why it is hard (the book page)
    config: dict = field(default_factory=dict)   #: the ridge config (solver fourier); {} if refused
    #: ``[[t, x0], ...]``: the moving line's path, written as path.csv beside the case file
    path: tuple = ()
    steady: bool = False            #: the steady travelling ridge (``[fourier] steady = true``)
    refused: str = ""               #: why the suite has no reference (one line); "" if it has
    #: the solvers whose run and disagreement are the reference where no exact solution exists
    #: (the first is written, ``|first − second|`` is the measured error bound); () = exact
    pair: tuple = ()
    #: ``[fourier]`` quadrature of the reference run and of its refined twin (the error bound),
    #: where the default's is not good to 8 digits ({}: the defaults; ridge.suite.build.REFINED)
    quadrature: dict = field(default_factory=dict)
    refined: dict = field(default_factory=dict)
    #: "folder": one result folder in the ridge result format; "drag-curve": the steady drag
    #: F_d(v) and its peak (:mod:`ridge.suite.drag`)
    kind: str = "folder"
    #: finite strain (no exact solution, no second solver): our finite-strain FEM on its mesh
    #: refined by each factor (ridge.meshes.defaults.refined); the last is written, the bound is
    #: ridge.verification.verifier.FINITE_SAFETY × its difference from the one before, the
    #: first gives the observed order (ridge.suite.build.generate)
    mesh_levels: tuple = ()
    #: the case's own parameters beyond G, G1, gamma, m (``"section.key"``, or several joined
    #: by ``&`` changed together): the sensitivity study (scripts/bench_suite.py) changes each
    #: by 1 % too
    own: tuple = ()

    @property
    def has_reference(self) -> bool:
        return not self.refused

    @property
    def finite(self) -> bool:
        """Finite strain: referenced by our FEM at :attr:`mesh_levels`."""
        return bool(self.mesh_levels)

    def run_config(self, path_file: str | None = None) -> dict:
        """The config of ``ridge run`` (solver fourier; the pair's first solver; the
        finite-strain FEM), ``path_file`` the path CSV if any."""
        solver = self.pair[0] if self.pair else "fem" if self.finite else "fourier"
        cfg = merge_tables({"solver": solver}, self.config,
                     {"output": {"fields": False, "checkpoint_every": 0}})
        if self.finite:
            cfg = merge_tables(cfg, {"fem": {"kinematics": "finite"}})
        if self.path:
            cfg = merge_tables(cfg, {"load": {"path": path_file or "path.csv"}})
        if self.steady:
            cfg = merge_tables(cfg, {"fourier": {"steady": True}})
        if self.quadrature:
            cfg = merge_tables(cfg, {"fourier": self.quadrature})
        return cfg


CASES: tuple[SuiteCase, ...] = (
    SuiteCase("paper-static", "The paper's layer, relaxed",
              "the static ridge: G∞ and the surface-tension term",
              "A Zener layer (G = 0.1, G1 = 100) of thickness H bonded to a rigid base, pulled up by a "
              "vertical Gaussian line force of strength γ = 0.2 and width m = 1e-4 at x = 0: the "
              "relaxed ridge (t = ∞, modulus G).",
              "The load is four decades narrower than the layer: the tip is the balance of the solid "
              "surface tension and the line force (Neumann's slope −γ/2 just outside it), the ridge's "
              "height a logarithm of H/m. A code must grade its mesh over five decades.",
              merge_tables(PAPER, {"case": "static"})),
    SuiteCase("paper-growth", "The paper's ridge growing",
              "viscoelastic growth from the instantaneous to the relaxed ridge",
              "The paper's layer and load, switched on at t = 0: the ridge grows from the "
              "instantaneous (modulus G + G1) response to the relaxed one.",
              "G1/G = 1000: the instantaneous ridge is a thousand times stiffer, and the tip rounds "
              "over times t ~ G/G1 ... 1 in units of η/G; the time step must follow the growth "
              "over four decades of t.",
              merge_tables(PAPER, SHORT, {"case": "growth"})),
    SuiteCase("paper-decay", "The paper's ridge decaying",
              "relaxation after the load is removed",
              "The paper's relaxed ridge, the load removed at t = 0: the instantaneous elastic "
              "recoil, then the viscoelastic decay.",
              "The recoil at 0+ removes almost all of the tip (what remains is G/(G + G1) of it): "
              "the slope near the line changes sign and crosses zero, so absolute errors matter.",
              merge_tables(PAPER, SHORT, {"case": "decay"})),
    SuiteCase("stiff-layer", "A stiff layer",
              "the capillary limit's opposite: elasticity dominates",
              "G = 10, G1 = 1000: the elastocapillary length γs/G is a tenth of the layer "
              "thickness; the ridge is small and elastic.",
              "The ridge is a hundred times lower than the paper's, while the tip's slope stays "
              "Neumann's: relative errors of the height are the stiff regime's.",
              merge_tables(PAPER, SHORT, {"case": "growth", "material": {"G": 10.0, "G1": 1000.0}})),
    SuiteCase("soft-layer", "A soft layer",
              "the capillary regime: surface tension dominates",
              "G = 0.01, G1 = 1: the elastocapillary length is a hundred layer thicknesses; the "
              "solid surface tension carries the load over the whole layer.",
              "The ridge spreads over tens of H: the clamped ends of a finite layer are felt unless "
              "the layer is long (at L = 50 they move the ridge by 9e-4 of its height; the case's "
              "layer is L = 200, where the infinite layer stands for it to 3e-13), and the "
              "tension term is most of the answer.",
              merge_tables(PAPER, SHORT, {"case": "growth", "material": {"G": 0.01, "G1": 1.0},
                                    "geometry": {"L": 200.0}})),
    SuiteCase("prony-two-arm", "A two-arm Prony solid",
              "two relaxation times (G_i, τ_i) = (10, 0.01), (3, 0.3)",
              "A generalised Maxwell solid, G∞ = 0.3 with two arms, under the paper's load, growing.",
              "Two time scales two decades apart: a time integrator must resolve both, and the "
              "history is not one exponential in any mode.",
              merge_tables(PAPER, SHORT, {"case": "growth",
                                    "material": {"model": "prony", "G": 0.3, "G1": None,
                                                 "arms": [[10.0, 0.01], [3.0, 0.3]]}})),
    SuiteCase("power-law-gel", "A power-law gel",
              "the power-law creep μ(s) = G[1 + (s τc)^n], n = 1/2",
              "A gel with the power-law modulus of silicone gels (n = 1/2, τc = 1), G = 0.3, under "
              "the paper's load, growing.",
              "No finite set of relaxation times: the instantaneous modulus is infinite (the ridge "
              "starts at zero) and the growth is algebraic; a code must fit arms over the whole "
              "window or invert μ(s) itself.",
              merge_tables(PAPER, SHORT, {"case": "growth",
                                    "material": {"model": "power-law", "G": 0.3, "G1": None,
                                                 "n": 0.5, "tau_c": 1.0},
                                    "time": {"dt_first": 1e-6}})),
    SuiteCase("tilted-line", "A tilted line (θ = 60°)",
              "the tangential pull γ cos θ and u_x at the line",
              "The paper's layer under a line pulling at the contact angle θ = 60° (liquid on "
              "x < 0): a vertical pull γ sin θ and a tangential one −γ cos θ, growing.",
              "The ridge is asymmetric and the surface is sheared: u_x at the line is of the order "
              "of u_y, and a sign error in u_x or in the tangential traction shows here.",
              merge_tables(PAPER, SHORT, {"case": "growth", "load": {"theta": 60.0}})),
    SuiteCase("drop", "A 2D drop (R = 2H, θ = 60°)",
              "two lines with their Laplace pressure",
              "A two-dimensional drop of half-width R = 2 on the paper's layer: lines at ±R pulling "
              "with (∓γ cos θ, γ sin θ), θ = 60°, and the Laplace pressure γ sin θ / R pushing down "
              "between them; relaxed, on a layer of length L = 100 (at L = 50 the ends feel it: 2e-6 of the ridge).",
              "The pressure balances the lines' vertical pull: the net force is zero, so the far "
              "field vanishes and the answer is a difference of two large ridges and a dip.",
              merge_tables(PAPER, {"case": "static", "load": {"theta": 60.0, "drop_R": 2.0},
                             "geometry": {"L": 100.0}})),
    SuiteCase("shuttleworth", "A Shuttleworth surface (Λ = 5 γs)",
              "the tangential surface stress Λ ∂²u_x/∂x² beside γs ∂²u_y/∂x²",
              "The paper's layer and load, growing, under a solid surface whose stress rises with "
              "its stretch, Υ(λ) = γs + Λ (λ − 1) with Λ = 5 γs on both sides: in the linear "
              "theory a tangential traction Λ ∂²u_x/∂x² on the top beside the normal "
              "γs ∂²u_y/∂x² (docs/theory/shuttleworth.md).",
              "The surface resists being stretched, so the tangential and normal tractions "
              "couple in every mode (a 2×2 system per wavenumber) and the surface's u_x is held "
              "back: a code that drops the tangential term, or puts it on u_y, gets u_x wrong by "
              "a factor and the ridge's height by a few per cent. The stiff surface carries the pull "
              "along the layer, over a shear-lag length √(Λ H/G) ≈ 7 H: at L = 50 the clamped "
              "ends move the ridge by 5e-3 of its height, the case's layer is L = 200.",
              merge_tables(PAPER, SHORT, {"case": "growth", "geometry": {"L": 200.0},
                                    "surface": {"stiffness": 5.0, "stiffness_inside": 5.0}}),
              refined={**REFINED, "talbot_nodes": 32},
              # one stiffness for both sides: the exact solution has no other
              own=("surface.stiffness&surface.stiffness_inside",)),
    SuiteCase("axisymmetric-drop", "A sessile drop on an axisymmetric layer (R = 2H, θ = 60°)",
              "a circular contact line: both curvatures of the surface, the hoop strain",
              "A sessile drop of contact radius R = 2 H and contact angle θ = 60° on a Zener "
              "layer (G = 0.3, G1 = 100) occupying r < L/2: a ring force γ sin θ up and γ cos θ "
              "toward the axis at r = R, the Laplace pressure 2γ sin θ / R of a spherical cap "
              "under it, growing (docs/theory/axisymmetric.md).",
              "The solution is a Hankel transform (J0 for u_z, J1 for u_r): a plane-strain code "
              "or a missing hoop term u_r/r is off by the drop's curvature, of order H/R, and the "
              "centre's dip is the balance of the pressure against the ring.",
              merge_tables(PAPER, SHORT, {"case": "growth", "material": {"G": 0.3},
                                    "geometry": {"axisymmetric": True},
                                    "load": {"drop_R": 2.0, "theta": 60.0}}),
              own=("load.drop_R", "load.theta")),
    SuiteCase("poroelastic-growth", "A poroelastic gel, drained top (ν = 0.3)",
              "the ridge growing as the solvent flows: incompressible at 0+, drained at ∞",
              "A swollen gel under the paper's load: drained shear modulus G = 0.1, Poisson "
              "ratio ν = 0.3, consolidation coefficient D = 1 (times in H²/D), the top drained "
              "(p = 0), base impermeable; growing from the incompressible ridge at 0+ towards "
              "the compressible drained one (docs/theory/poroelastic.md).",
              "The time scale is diffusive, not a relaxation time: near the drained top the "
              "pore pressure has a boundary layer of thickness √(D t), so the early history is "
              "a √t law that a time integrator or a mesh coarser than √(D t) misses.",
              merge_tables(PAPER, SHORT, {"case": "growth",
                                    "material": {"model": "poroelastic", "G": 0.1, "G1": None,
                                                 "nu": 0.3, "D": 1.0, "top": "drained"}}),
              refined={**REFINED, "talbot_nodes": 32},
              own=("material.nu", "material.D")),
    SuiteCase("unequal-tensions", "Unequal solid tensions",
              "γSL ≠ γSV: the solid tension jumps at the line",
              "The paper's case with the solid's tension under the liquid half of the outside "
              "one's (gamma_inside = 0.5).",
              "The tension term has a variable coefficient: no Fourier solution exists. The net "
              "tangential pull γSV − γSL = 0.5 at the line shears the layer: u_x is sixty times "
              "the ridge's height.",
              merge_tables(PAPER, {"case": "static", "surface": {"gamma_inside": 0.5}}),
              pair=("fem", "bem")),
    SuiteCase("moving-line", "A line moving at v = 1",
              "the transient of a line set moving: x0, uy_line, drag, the peak",
              "The moving line's layer (G = 0.3, G1 = 30, m = 1e-3) relaxed under a line at rest; "
              "at t = 0 the line starts moving at v = 1 (units H G/η), reported in its frame.",
              "The material flows through the line: a code in the lab frame must resolve the load "
              "along its whole path, one in the line's frame must carry the history; the drag is "
              "a small difference (the ridge's tilt).",
              merge_tables(MOVING, SHORT, {"case": "moving", "load": {"velocity": 1.0},
                                     "output": {"probes": [-0.01, 0.01, -1.0, 1.0]}}),
              quadrature=MOVING_QUADRATURE, refined=MOVING_REFINED),
    SuiteCase("steady-ridge", "The steady travelling ridge at v = 1",
              "the co-moving ridge U(x − vt) and its drag F_d(v)",
              "The moving line's layer under a line travelling at v = 1 for ever: the steady ridge "
              "in the line's frame, one row at t = ∞.",
              "The steady state is the long-time limit of the moving line; a time-marching code "
              "must run long and travel far to reach it, the drag is the power dissipated.",
              merge_tables(MOVING, {"case": "moving", "load": {"velocity": 1.0},
                              "output": {"probes": [-0.01, 0.01, -1.0, 1.0]}}),
              steady=True),
    SuiteCase("drag-curve", "The steady drag curve F_d(v) and its peak",
              "F_d(v) over six decades of speed, the peak v*, F_d(v*)",
              "The moving line's layer (G = 0.3, G1 = 30, m = 1e-3) under a line travelling at "
              "constant speed v for ever: the braking force of the steady ridge against v, from "
              "v = 1e-3 to 1e3 (25 speeds), and its maximum v*, F_d(v*).",
              "The drag is the ridge's tilt, a small odd part of a large even ridge; it vanishes "
              "at both ends (the relaxed ridge at v → 0, the instantaneous one at v → ∞) and peaks "
              "where the line's passage time matches the layer's relaxation: a code must get the "
              "dissipation, not just the shape.",
              merge_tables(MOVING, {"case": "moving", "load": {"velocity": 1.0}}),
              steady=True, kind="drag-curve"),
    SuiteCase("stick-slip", "A stick–slip path",
              "a piecewise-linear path: stops, jumps, the drag's sign at rest",
              "The moving line's layer under a line that slips by 0.5 H in 0.2 η/G, sticks for "
              "0.2, and slips again, twice.",
              "The velocity jumps at the knots: a time integrator loses its order across a kink "
              "unless it steps onto it; while the line sticks the ridge relaxes under it and the "
              "drag decays (its sign is the last motion's).",
              merge_tables(MOVING, {"case": "moving", "time": {"t_end": 1.0},
                              "output": {"snapshots": [0.0, 0.2, 0.4, 1.0],
                                         "probes": [-0.01, 0.01, -1.0, 1.0]}}),
              path=((0.0, 0.0), (0.2, 0.5), (0.4, 0.5), (0.6, 1.0), (0.8, 1.0)),
              quadrature=MOVING_REFINED, refined=STICK_SLIP_REFINED),
    SuiteCase("finite-moderate", "Finite strain at a moderate load",
              "large-deformation kinematics (γ/G = 0.2)",
              "A neo-Hookean layer (G = 1) under a line of width m = 1e-2 and γ = 0.2, statically: "
              "ridge's FEM with [fem] kinematics = finite, the line force on the deformed surface.",
              "The tip's angle approaches Neumann's asin(γ/2γs) only with the deformed load; no "
              "closed form exists, so the reference is a refinement study of one code.",
              {"case": "static", "material": {"G": 1.0, "G1": 100.0}, "geometry": {"L": 50.0},
               "load": {"gamma": 0.2, "m": 1e-2}},
              mesh_levels=FINITE_LEVELS),
    SuiteCase("de-pascalis", "de Pascalis et al.'s large deformation",
              "finite strain at γ/G ≈ 0.5 (G = 2.7, γ = 1.33)",
              "de Pascalis et al.'s case: a neo-Hookean layer, G = 2.7, γ = 1.33, static, the line "
              "force on the deformed surface.",
              "Strains of order one at the tip; the linear theory is off by tens of percent, and "
              "the slope next to the line converges slowest (two digits).",
              {"case": "static", "material": {"G": 2.7, "G1": 100.0}, "geometry": {"L": 50.0},
               "load": {"gamma": 1.33, "m": 1e-2}},
              mesh_levels=FINITE_LEVELS),
)


def names() -> list[str]:
    return [c.name for c in CASES]


def case(name: str) -> SuiteCase:
    """The suite case ``name``; a one-line ConfigError naming the allowed names otherwise."""
    from ridge.problem.schema import ConfigError

    for c in CASES:
        if c.name == name:
            return c
    raise ConfigError(f"suite case {name!r}: unknown; allowed: {', '.join(names())}")
