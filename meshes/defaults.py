"""Default mesh sizes from the physics: the load width, the elastocapillary length, ``H``.

The solution has three length scales (docs/theory/layer.md, docs/theory/exact.md; lengths in units of ``H = 1``,
``γs = 1``):

- the load width ``m``: the Gaussian ``e^{−x²/m²}`` and the slope's rise from 0 to Neumann's
  ``−γ/2`` happen within ``|x| ≲ 3m`` (``e^{−9} ≈ 1e−4``);
- the elastocapillary length ``ℓ = γs/(2 G_max)``, where the solid surface tension hands the
  ridge over to elasticity (the wavenumber at which ``γs k²`` equals the layer's stiffness
  ``c(k) G ≈ 2 |k| G`` of docs/theory/exact.md). ``G_max`` is the stiffest modulus the run solves with: ``G`` for
  a static run, the instantaneous ``G + Σ G_i`` at ``0⁺`` otherwise;
- the thickness ``H``, beyond which the field is smooth (``h_max``).

The size law of :class:`ridge.meshes.options.MeshOptions`: uniform ``h_min = h_load = m/a_k`` for
``d ≤ load_radius = c_l m``; grading at ``tip_rate`` up to ``tip_radius = ℓ/c_t`` (inside the
Neumann cone, where ``u_y`` is linear in ``|x|`` plus the smoothed load and any degree-``k``
element is near exact); for P3 a finer grading ``ec_rate`` across the elastocapillary
transition up to ``ec_radius = c_e ℓ``; then the relative grading ``h ≈ rate · d`` (the field
varies on the scale of ``d`` itself between ``m`` and ``H``: its error is then uniform per decade, the same
at ``G = 1e−3`` and ``1e4``); capped at ``h_max``.

The numbers per degree were chosen by ``scripts/bench_fem.py --defaults`` (the accuracy table
of ``results/bench/fem_defaults.csv``): max relative error ≤ 1e−4 in ``u_y,max`` and in the
slopes at ``1e−3`` and ``1e−2`` across ``G ∈ [1e−3, 1e4]`` and ``m ∈ [1e−7, 1e−2]``.

What the old fixed defaults did wrong (issue 17): ``tip_rate = 0.4`` from ``d = 0`` made the
elements ``≈ m`` at ``d = 2m``, where the slope still turns towards Neumann — a ±1.5e−3 wiggle of
``γ/2`` there (the load's quadrature is not it: degree 30 changes nothing), and ``|slope|``
overshot Neumann; and the fixed ``tip_radius = 1e−3`` swallowed the elastocapillary length of
stiff layers (``ℓ = 1.7e−4`` at ``G = 3000``: −2e−4 in ``u_y,max``, −1.8e−3 in the slope at
``1e−3``).
"""

from __future__ import annotations

import math

__all__ = ["AUTO_KEYS", "SIZES", "STEPPED", "LEGACY", "physics_sizes", "for_config",
           "marches_in_steps",
           "legacy_resolved", "stiffest_modulus", "sizes_used", "refined", "REFINED_KEYS",
           "finite_reference_base"]

#: the size-law keys of :class:`ridge.meshes.options.MeshOptions` whose default 0 means "from the
#: physics" (this module)
AUTO_KEYS = ("h_min", "rate", "h_max", "tip_rate", "tip_radius", "load_radius", "h_load",
             "ec_rate", "ec_radius")

#: per degree: h_min = m/a, load_radius = c_l m, tip_radius = ℓ/c_t, tip_rate, the
#: elastocapillary zone's ec_radius = c_e ℓ and ec_rate (absent: no such zone, ec_rate = rate),
#: rate, h_max.
#: P3's load zone, m/3 over 2m (was m/2 over 3m): inside a wide load the slope is a small
#: fraction of its scale (x = 1e−3 = m/10 at m = 1e−2) and m/2 left 1.8e−4 there (1.7e−4 at
#: G = 1e−3); m/3 gives 4.6e−5 (2.2e−5) with fewer cells (442 vs 460), and the paper's
#: 0⁺ mesh keeps its cost (834 vs 826 cells); 3m → 2m: the slope's rise is resolved by the
#: finer zone plus the tip grading (no overshoot of Neumann: tests/test_fem_degree.py)
#: P3's elastocapillary zone (issue 17's FEM–BEM agreement at the defaults, ≤ 1e−5): the
#: slope at x = 2ℓ (the paper's probe 1e−2 at 0⁺) needs h ≲ 0.16 d across the transition
#: ℓ/20 … 3ℓ, u_y,max a far grading of ~0.27 (it accumulates over every decade out to d ~ H);
#: inside ℓ/20 the Neumann cone keeps 0.8. On the paper's growth mesh (G_max = 100.1, 22.7k
#: DOFs, was 9.9k) the 0⁺ errors fell from −2.2e−5 / −3.8e−5 (u_y,max / slope(1e−2)) to
#: −2.3e−6 / −1.2e−6, the relaxed state's to ≤ 9.6e−7; neighbours (rate 0.26, 0.28, c_e 2.5,
#: ec_rate 0.155, 0.17) stay ≤ 2.3e−6; every range end and corner of G ∈ [1e−3, 1e4],
#: m ∈ [1e−7, 1e−2] stays ≤ 7.1e−5 (G = 1e4, m = 1e−2). Measured with static solves against
#: exact (scripts/bench_fem.py --defaults; the search, by mesh scans, found m/2 over 1.5m in
#: the load zone 20 % cheaper but 2e−3 off at that corner, the tip grading at 0.16 from the
#: load zone outwards 22k DOFs here and 3.5x more for soft layers, where ℓ ≳ H)
SIZES = {
    2: {"a": 5.0, "c_l": 3.0, "c_t": 5.0, "tip_rate": 0.4, "rate": 0.12, "h_max": 0.5},
    3: {"a": 3.0, "c_l": 2.0, "c_t": 20.0, "tip_rate": 0.8, "c_e": 3.0, "ec_rate": 0.16,
        "rate": 0.27, "h_max": 1.0},
}
#: the elastocapillary zone's outer radius in ℓ where a law has no zone of its own (its ec_rate
#: is then its rate, the zone changes nothing) — for an explicit ``[mesh] ec_rate`` there
C_E = 3.0
#: ... and for a history marched in steps (``[time] method = "step"``, a moving line): the
#: spatial error is balanced against the default grid's time error (3e−5 on the paper's growth,
#: 1e−4 for issue 13's moving line), so P3 keeps the three-zone law it was verified with there
#: (paper's 0⁺: −2.2e−5 / −3.8e−5 at 9.9k DOFs; the modal law's 22.7k DOFs would make a stepped
#: growth 2.6x dearer, 8.9 s against 3.4 s CPU, measured, for an error the time step still
#: sets, and issue 13's moving run ~2x over its 60 s)
STEPPED = {3: {"a": 3.0, "c_l": 2.0, "c_t": 5.0, "tip_rate": 0.8, "rate": 0.4, "h_max": 1.0}}


#: the fixed sizes before issue 17 (no uniform load zone: a zone of 1e−12), on which the
#: finite-strain FEM was verified (fem/finite_strain.py: its Newton and tip-angle tests): on
#: the physics-based P2 law its one-step Newton at γ = 0.05 (G = 1, m = 1e−2) no longer
#: converged and the Jacobian check failed (measured at merge time)
LEGACY = {"h_min": 2e-5, "rate": 0.2, "h_max": 0.5, "tip_rate": 0.4, "tip_radius": 1e-3,
          "load_radius": 1e-12, "ec_rate": 0.2, "ec_radius": 1e-3}


def legacy_resolved(options):
    """``options`` with every ``0`` replaced by :data:`LEGACY` (``h_load``: ``h_min``)."""
    import dataclasses

    values = {k: getattr(options, k) or v for k, v in LEGACY.items()}
    values["h_load"] = options.h_load or values["h_min"]
    return dataclasses.replace(options, **values)


#: what a refinement level divides: every size and every grading's slope ``dh/dd`` (the zones'
#: radii stay), so that the size field ``h(d)`` is divided everywhere
REFINED_KEYS = ("h_min", "h_load", "h_max", "rate", "tip_rate", "ec_rate")


def refined(options, factor: float) -> dict:
    """The ``[mesh]`` table of resolved ``options`` with ``h(d)`` divided by ``factor``
    everywhere (:data:`REFINED_KEYS` divided, the zones' radii as they are, explicit): a level
    of a refinement study, e.g. the finite-strain references of ``ridge verify``."""
    table = {k: getattr(options, k) for k in AUTO_KEYS}
    table.update({k: getattr(options, k) / factor for k in REFINED_KEYS})
    return table


#: the finite-strain FEM's mesh (its default, and the base of ridge verify's and the suite's
#: references): the sizes it was verified on (:data:`LEGACY`) with a load zone of
#: FINITE_LOAD_ZONE m at m/FINITE_LOAD_A. LEGACY has none: a Gaussian of width m = 1e-2 met
#: elements of 6e-3 at 3m, where de Pascalis's profiles parted by 3 % in the slope between it
#: and its 2x refinement (0.6 % with this zone, measured), and a run on LEGACY alone failed
#: ridge verify (4 of 10 checks at G = 2.7, gamma = 1.33, m = 1e-2; it passes with the zone)
FINITE_LOAD_ZONE = 3.0
FINITE_LOAD_A = 5.0


def finite_reference_base(options, m: float | None):
    """The resolved mesh of the finite-strain FEM for a load of width ``m`` (None: a point
    load, which has no width to resolve) from ``[mesh]`` ``options`` (passed in:
    :mod:`ridge.meshes.options` imports this module): :func:`legacy_resolved`, and where
    ``options`` set neither ``load_radius`` nor ``h_load``, a load zone of elements of
    ``max(m/FINITE_LOAD_A, h_min)`` within ``FINITE_LOAD_ZONE m``. ``MeshOptions()`` gives the
    references' base mesh (:func:`ridge.verification.verifier.finite_reference`)."""
    import dataclasses

    base = legacy_resolved(options)
    if m is None or options.load_radius or options.h_load:
        return base
    h_load = max(m / FINITE_LOAD_A, base.h_min)
    return dataclasses.replace(base, load_radius=FINITE_LOAD_ZONE * m, h_load=h_load)


def physics_sizes(m: float, G_max: float, degree: int = 2, L: float = math.inf,
                  stepped: bool = False) -> dict:
    """The size-law numbers for load width ``m``, stiffest modulus ``G_max`` (``γs/H`` units),
    element degree and layer length ``L`` (a short layer keeps at least 6 bulk elements along
    its length: ``h_max ≤ L/6``; :func:`ridge.meshes.options.check_against_load` refuses ``L/4``);
    ``stepped``: for a history marched in steps (:data:`STEPPED`)."""
    if degree not in SIZES:
        raise ValueError(f"degree = {degree}: no default mesh sizes (have {sorted(SIZES)})")
    c = STEPPED.get(degree, SIZES[degree]) if stepped else SIZES[degree]
    ell = 1.0 / (2.0 * G_max)  # elastocapillary length γs/(2 G_max), H = γs = 1
    load_radius = c["c_l"] * m
    h_max = min(c["h_max"], L / 6.0)
    h_load = min(m / c["a"], 0.5 * h_max)
    tip_radius = min(max(ell / c["c_t"], load_radius), 0.5)
    return {"h_load": h_load, "h_min": h_load, "load_radius": min(load_radius, 0.5),
            "tip_radius": tip_radius, "tip_rate": c["tip_rate"], "rate": c["rate"],
            "h_max": h_max, "ec_rate": c.get("ec_rate", c["rate"]),
            "ec_radius": min(max(c.get("c_e", C_E) * ell, tip_radius), 0.5)}


def stiffest_modulus(config) -> float:
    """``G`` for a static run; ``G(0⁺) = G∞ + Σ G_i`` when the run solves the ``0⁺`` jump."""
    from ridge.problem.parameters import Case

    if Case(config.case) is Case.STATIC:
        return config.params.G
    return config.material.G0


#: tip grading when a line pulls tangentially (θ ≠ 90°, or a tension jump): ``u_x`` there is
#: logarithmic in the distance to the line, and P3's 0.8 left 2.7e−4 of it at the lines
#: (θ = 60°, m = 1e−3, G = 0.3, static); 0.4 gives 3.7e−5 (6e−6 in ``u_y``) at 9.9k DOFs,
#: measured against exact/kernel2.py; refining the load zone instead changed nothing
TANGENTIAL_TIP_RATE = 0.4


def for_config(config):
    """The run's ``[mesh]`` options with every physics default filled in (a finer tip grading,
    :data:`TANGENTIAL_TIP_RATE`, when a line pulls tangentially)."""
    import dataclasses

    fem = config.section("fem")
    mesh = config.section("mesh")
    tangential = any(ln.fx != 0.0 for ln in config.load.lines) or not config.tension.uniform
    if tangential and not mesh.tip_rate:
        mesh = dataclasses.replace(mesh, tip_rate=min(TANGENTIAL_TIP_RATE,
                                                      SIZES[fem.element_degree]["tip_rate"]))
    return mesh.resolved(config.params.m, stiffest_modulus(config), fem.element_degree,
                         L=config.params.L, stepped=marches_in_steps(config))


def marches_in_steps(config) -> bool:
    """A history the FEM marches in time steps (``ridge.runner.solvers.time_method``): the mesh law
    of :data:`STEPPED`. Static runs and modal histories have no time error: :data:`SIZES`."""
    from ridge.problem.parameters import Case
    from ridge.runner.solvers import time_method

    return Case(config.case) is not Case.STATIC and time_method(config)[0] == "step"


def sizes_used(options) -> dict:
    """The size-law numbers of resolved options (for ``summary.json``: the config shows 0s)."""
    return {k: getattr(options, k) for k in AUTO_KEYS}
