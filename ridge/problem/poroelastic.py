"""A poroelastic layer (a gel swollen by its solvent): the material and its surface response.

Linear poroelasticity with incompressible constituents (Biot, *J. Appl. Phys.* 12, 155 (1941),
DOI 10.1063/1.1712886; Coussy, *Poromechanics*, Wiley 2004, DOI 10.1002/0470092718), plane
strain, docs/theory/poroelastic.md::

    σ = 2G ε + λ tr ε I − p I,   λ = 2Gν/(1 − 2ν)         (G, ν the drained moduli)
    div σ = 0,   ∂t tr ε − κ ∇²p = 0                        (Darcy q = −κ∇p, volume balance)

with ``D = κ (λ + 2G) = 2Gκ(1 − ν)/(1 − 2ν)`` the consolidation coefficient; times are in the
unit of ``D`` (``D = 1``: ``H²/D``). Base ``y = −H``: bonded and impermeable; top ``y = 0``: the
normal traction of the load and the solid surface tension on the total stress, ``σ_xy = 0``, and
``p = 0`` (``top = "drained"``) or ``∂p/∂y = 0`` (``"sealed"``).

This is a different kind of material from :class:`ridge.problem.material.Material` (a modulus
``μ(s)`` times the incompressible kernel): the layer's response to a normal surface traction,
Laplace-transformed in time and Fourier-transformed in ``x``, is not ``K/(2kμ)``. So the
material answers what the solvers ask of it:

- :meth:`Poroelastic.surface_compliance` — ``C_y(k, s) = û_y/σ̂_yy`` and ``C_x = û_x/(i σ̂_yy)``
  at the top (the exact solver inverts ``C_y/(s(1 + γs k² C_y))`` on Talbot's contour);
- :meth:`Poroelastic.instant_compliance` (``s → ∞``, ``0⁺``: the incompressible layer with ``G``)
  and :meth:`Poroelastic.drained_compliance` (``s = 0``, ``t → ∞``: the compressible layer);
- :attr:`Poroelastic.lam`, :attr:`Poroelastic.kappa`, :attr:`Poroelastic.sealed` — the
  coefficients of the FEM's weak form (fem/poroelastic.py).

**The modes** (per wavenumber ``k > 0``, Laplace variable ``s``, fields ``∝ e^{ikx}``). Taking the
divergence of the equilibrium gives ``(∇² − s/D) tr ε = 0``; the general solution is the sum of

- four *incompressible* (Stokes) modes, ``tr ε = 0`` and ``p`` harmonic, from the stream
  function ``Ψ = g(y) e^{ikx}``, ``g ∈ {e^{bz}, z e^{bz}}``, ``b = ±k``: ``u = (g', −ik g)``,
  ``p = −(iG/k)(g''' − k²g')``;
- two *diffusive* modes ``u = ∇ψ``, ``ψ = e^{az} e^{ikx}``, ``a = ±n``, ``n = √(k² + s/D)``:
  ``tr ε = (s/D) ψ``, ``p = (λ + 2G) tr ε``.

As ``s → 0`` a diffusive mode tends to a Stokes one (``n → k``) and the basis degenerates; each
is therefore replaced by its difference from the Stokes mode ``(ik/b) e^{bz}`` divided by
``a − b``, which tends to the drained (Navier) mode ``z e^{kz}``: with
``E₁ = (e^{az} − e^{bz})/(a − b) = e^{bz} z φ₁((a − b)z)``, ``φ₁(w) = (e^w − 1)/w``,
``a − b = ±(s/D)/(n + k)`` (no cancellation), its top quantities are
``u = (ik E₁, aE₁ + e^{bz})``, ``σ_xy = 2iGk(aE₁ + e^{bz})``, ``σ_yy = 2Gk² E₁``,
``p = (λ + 2G)(a + b) e^{az}``. The modes are anchored at the boundary they decay from
(``z = y`` for ``b = +k``, ``z = y + H`` for ``b = −k``), so no exponential exceeds 1 at any
``k``. Six boundary conditions give a 6×6 linear system per ``(k, s)``, solved (batched, rows
and columns equilibrated) by LAPACK.

Checked (tests/test_poroelastic.py): ``s → ∞`` is the incompressible kernel of
docs/theory/exact.md, ``s = 0`` the closed form of the compressible layer on a rigid base
(:func:`compressible_layer_compliance`, an independent derivation), the rate ``s^{−1/2}`` of
the approach to ``0⁺`` (a boundary layer of thickness ``√(D/s)``), and the FEM.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Poroelastic", "TOPS", "compressible_layer_compliance", "incompressible_compliance",
           "parse_poroelastic", "check_reach"]

TOPS = ("drained", "sealed")


def parse_poroelastic(table: dict, fields: dict) -> dict:
    """The poroelastic keys of a raw ``[material]`` table, checked (one-line ConfigError):
    ``nu`` in ``[0, 0.5)`` (``0.5`` is said to be the incompressible model), ``D`` or ``kappa``
    (not both) in ``(0, inf)``, ``top``."""
    from ridge.problem.schema import POSITIVE, ConfigError, check_value, number

    out = {}
    if "nu" in table:
        nu = table["nu"]
        if isinstance(nu, (int, float)) and not isinstance(nu, bool) and math.isfinite(nu) \
                and nu >= 0.5:
            raise ConfigError(f"[material] nu = {number(float(nu))}: must be in [0, 0.5); nu = 0.5 "
                              "(or above) is the incompressible layer: use model = \"zener\", "
                              "\"prony\" or \"power-law\"")
        out["nu"] = check_value("[material] nu", nu, float, fields["nu"].metadata)
    if "D" in table and "kappa" in table:
        raise ConfigError(f"[material] kappa = {table['kappa']!r}: give D or kappa, not both "
                          "(D = 2G kappa (1 - nu)/(1 - 2nu))")
    if "D" in table:
        out["D"] = check_value("[material] D", table["D"], float, fields["D"].metadata)
    if "kappa" in table:
        out["kappa"] = check_value("[material] kappa", table["kappa"], float,
                                   {"range": POSITIVE, "finite": True})
    if "top" in table:
        out["top"] = check_value("[material] top", table["top"], str, fields["top"].metadata)
    return out


#: what each solver carries of a poroelastic layer (check_reach)
REACH = {"fourier": "the exact Fourier solution (Talbot inversion of C(k, s))",
         "fem": "the linear FEM, stepped (fem/poroelastic.py)"}


def check_reach(config) -> None:
    """Refuse, in one line, what no solver carries for ``model = "poroelastic"``: the BEM (a
    time-domain poroelastic BEM is out of reach for its compact core), a moving or non-paper
    load, the exact solver's recursion, the finite-strain FEM, the modal time method."""
    from ridge.problem.parameters import Case
    from ridge.problem.schema import ConfigError

    head = "[material] model = \"poroelastic\": "
    if config.solver not in REACH:
        raise ConfigError(f"{head}solver = {config.solver!r} has no poroelastic form (a "
                          "time-domain poroelastic BEM is out of reach for its compact core); "
                          "use solver = \"fourier\" or \"fem\"")
    if config.case in (Case.MOVING, Case.DRIVEN):
        raise ConfigError(f"{head}case = \"{config.case.value}\" is not carried (yet); use "
                          "static, growth or decay")
    if config.tension.stiff:  # the poroelastic compliance has no surface stiffness term
        key = "stiffness" if config.tension.stiffness != 0.0 else "stiffness_inside"
        raise ConfigError(f"[surface] {key} = {getattr(config.tension, key):g}: the poroelastic "
                          "layer carries a constant solid surface tension only (yet); allowed: 0")
    if not config.load.single_vertical_line:
        changed = next(iter(config.loading.changed().items()), ("load", "?"))
        raise ConfigError(f"[load] {changed[0]} = {changed[1]!r}: the poroelastic layer carries "
                          "the paper's one vertical line at x = 0 only (yet)")
    if config.solver == "fourier" and config.section("fourier").time == "recursion":
        raise ConfigError(f"{head}[fourier] time = \"recursion\" marches Maxwell arms, and "
                          "this material has none; use \"exact\" or \"talbot\"")
    if config.solver == "fem":
        if config.section("fem").kinematics != "linear":
            raise ConfigError(f"{head}[fem] kinematics = \"finite\" is not carried; use "
                              "\"linear\"")
        if config.time.method == "modal":
            raise ConfigError(f"{head}[time] method = \"modal\" is not carried (the pencil "
                              "of the Maxwell arms); use \"step\" or \"auto\"")


def _phi1(w):
    """``(e^w − 1)/w`` for complex ``w`` (1 at 0), accurate near 0 (``expm1``)."""
    w = np.asarray(w, dtype=complex)
    out = np.ones_like(w)
    big = np.abs(w) > 1e-8
    out[big] = np.expm1(w[big]) / w[big]
    small = ~big
    out[small] = 1.0 + 0.5 * w[small]
    return out


def _stokes(kind: str, b, k, z, G):
    """``(u_x, u_y, σ_xy, σ_yy, p, ∂p/∂y)`` of the Stokes mode ``g = e^{bz}`` (``"E"``) or
    ``g = z e^{bz}`` (``"Z"``) at ``z``; ``b = ±k``."""
    e = np.exp(b * z)
    if kind == "E":
        zero = np.zeros_like(e)
        return (b * e, -1j * k * e, 2 * G * k * k * e, -2j * G * k * b * e, zero, zero)
    return ((1 + b * z) * e, -1j * k * z * e, G * (2 * b + 2 * k * k * z) * e,
            -2j * G * k * b * z * e, -2j * G * k * e, -2j * G * k * b * e)


def _diffusive(sign: int, k, n, d, z, G, M):
    """The scaled diffusive mode (``a = sign·n``, ``b = sign·k``, ``a − b = sign·d``) at ``z``."""
    a, b = sign * n, sign * k
    eb = np.exp(b * z)
    E1 = eb * z * _phi1(sign * d * z)
    ea = np.exp(a * z)
    return (1j * k * E1, a * E1 + eb, 2j * G * k * (a * E1 + eb), 2 * G * k * k * E1,
            M * (a + b) * ea, M * (a + b) * a * ea)


UX, UY, SXY, SYY, P, DP = range(6)
#: from this k on (H = 1) the layer is a half-space to round-off: the base couples to the top
#: through e^{−2k} and e^{−2 Re n}; on the inversion's contours (arg s < 150°: Talbot's 148°,
#: the windowed hyperbola's 149.6°, ridge.exact.talbot) Re n ≥ k/2, so
#: e^{−k} < 1e−17 at k = 40 (tests/test_poroelastic.py)
HALF_SPACE_K = 40.0


def _solve(rows, rhs):
    """Batched LAPACK solve of ``rows x = rhs`` (shape ``(..., m, m)``), rows and columns
    equilibrated."""
    A = np.asarray(rows)
    r = np.max(np.abs(A), axis=-1, keepdims=True)
    A = A / r
    c = np.max(np.abs(A), axis=-2, keepdims=True)
    A = A / c
    x = np.linalg.solve(A, (rhs / r[..., 0])[..., None])[..., 0]
    return x / c[..., 0, :]


def incompressible_compliance(k, G: float):
    """``(C_y, C_x)`` of the incompressible layer (thickness 1, modulus ``G``) from its four Stokes
    modes: the ``0⁺`` (``s → ∞``) response of the poroelastic layer. Equals ``K(k)/(2Gk)`` and
    ``R K/(2Gk)`` of docs/theory/exact.md (tests/test_poroelastic.py)."""
    k = np.asarray(k, dtype=float)
    top, base = np.zeros_like(k), np.full_like(k, -1.0)
    modes = []
    for kind, b, anchor in (("E", k, 0.0), ("Z", k, 0.0), ("E", -k, -1.0), ("Z", -k, -1.0)):
        modes.append((_stokes(kind, b, k, top - anchor, G), _stokes(kind, b, k, base - anchor, G)))
    A = np.empty(k.shape + (4, 4), dtype=complex)
    for j, (at_top, at_base) in enumerate(modes):
        A[..., 0, j], A[..., 1, j] = at_top[SXY], at_top[SYY]
        A[..., 2, j], A[..., 3, j] = at_base[UX], at_base[UY]
    rhs = np.zeros(k.shape + (4,), dtype=complex)
    rhs[..., 1] = 1.0
    x = _solve(A, rhs)
    uy = sum(x[..., j] * modes[j][0][UY] for j in range(4))
    ux = sum(x[..., j] * modes[j][0][UX] for j in range(4))
    return uy.real, (ux / 1j).real


def compressible_layer_compliance(k, G: float, nu: float):
    """``C_y = û_y/σ̂_yy`` at the top of a compressible elastic layer (thickness 1, shear modulus
    ``G``, Poisson ratio ``ν``) bonded to a rigid base, normal traction, no shear — the closed
    form of the literature (plane strain; cf. Style & Dufresne, *Soft Matter* 8, 7177 (2012),
    DOI 10.1039/C2SM25540E; Xu et al., *Nat. Commun.* 5, 4369 (2014), DOI 10.1038/ncomms5369)::

        C_y = (1 − ν)/(G k) · [(3 − 4ν) sinh 2q − 2q] / [(3 − 4ν) cosh 2q + 2q² + (1 − 2ν)² + 4(1 − ν)²]

    (``q = k``; ``ν = 1/2``: ``K(q)/(2Gk)``; ``q → 0``: ``(1 − 2ν)/(2G(1 − ν))``, the uniaxial
    strain of a thin film). Independent of :meth:`Poroelastic.surface_compliance`, whose
    ``s = 0`` it checks. Evaluated through ``e^{−2q}`` (no overflow)."""
    q = np.asarray(k, dtype=float)
    a = 3.0 - 4.0 * nu
    c0 = (1.0 - 2.0 * nu) ** 2 + 4.0 * (1.0 - nu) ** 2
    e = np.exp(-2.0 * q)
    num = a * 0.5 * (1.0 - e * e) - 2.0 * q * e
    den = a * 0.5 * (1.0 + e * e) + (2.0 * q * q + c0) * e
    small = q < 0.5  # 2q < 1: a sinh 2q − 2q = (a − 1) 2q + a (sinh 2q − 2q) by its series
    out = (1.0 - nu) / (G * q) * num / den
    z = 2.0 * q[small]
    term = z ** 3 / 6.0
    shz = term.copy()            # sinh z − z = Σ_{j≥1} z^{2j+1}/(2j+1)!: 12 terms, < 1e-30 left
    for j in range(2, 13):
        term = term * z * z / ((2 * j) * (2 * j + 1))
        shz += term
    out[small] = (1.0 - nu) / (G * q[small]) * ((a - 1.0) * z + a * shz) / (
        a * np.cosh(z) + 0.5 * z * z + c0)
    return out


@dataclass(frozen=True)
class Poroelastic:
    """The poroelastic material: drained ``G``, ``ν``; consolidation coefficient ``D``; top."""

    G: float
    nu: float
    D: float
    top: str = "drained"

    model = "poroelastic"
    #: no Maxwell arms: the viscoelastic machinery (recursions, Prony fits, modal poles) has
    #: nothing to march (ridge.problem.material.check_resolvable returns at once)
    arms = ()
    exact_arms = False

    @property
    def G_inf(self) -> float:
        return self.G

    @property
    def G0(self) -> float:
        """The ``0⁺`` shear modulus: ``G`` (no solvent has moved; the layer is incompressible)."""
        return self.G

    G0_exact = G0

    @property
    def lam(self) -> float:
        """Drained Lamé modulus ``λ = 2Gν/(1 − 2ν)``."""
        return 2.0 * self.G * self.nu / (1.0 - 2.0 * self.nu)

    @property
    def M(self) -> float:
        """P-wave (oedometric) drained modulus ``λ + 2G``."""
        return self.lam + 2.0 * self.G

    @property
    def kappa(self) -> float:
        """Permeability / solvent viscosity ``κ = D/(λ + 2G)``."""
        return self.D / self.M

    @property
    def sealed(self) -> bool:
        return self.top == "sealed"

    @staticmethod
    def kappa_to_D(G: float, nu: float, kappa: float) -> float:
        """``D = 2Gκ(1 − ν)/(1 − 2ν)`` (docs/theory/poroelastic.md)."""
        return 2.0 * G * kappa * (1.0 - nu) / (1.0 - 2.0 * nu)

    @classmethod
    def from_settings(cls, G: float, settings) -> "Poroelastic":
        """From :class:`ridge.problem.material.MaterialSettings` (``kappa > 0``: D from it)."""
        D = cls.kappa_to_D(G, settings.nu, settings.kappa) if settings.kappa > 0 else settings.D
        return cls(G, settings.nu, D, settings.top)

    # --- the layer's response ----------------------------------------------------------------
    def instant_compliance(self, k):
        """``(C_y, C_x)`` at ``0⁺`` (``s → ∞``): the incompressible layer with ``G``."""
        return incompressible_compliance(k, self.G)

    def drained_compliance(self, k):
        """``(C_y, C_x)`` as ``t → ∞`` (``s = 0``): the drained compressible layer."""
        Cy, Cx = self.surface_compliance(np.asarray(k, float), np.zeros(1))
        return Cy[..., 0].real, Cx[..., 0].real

    def surface_compliance(self, k, s):
        """``C_y(k, s) = û_y/σ̂_yy`` and ``C_x = û_x/(i σ̂_yy)`` at the top, for every pair of
        ``k`` (shape ``(n_k,)``, ``k > 0``) and ``s`` (any shape, complex, off the negative real
        axis; ``s = 0`` allowed): arrays of shape ``(n_k, *s.shape)``. Modes with
        ``k ≥ HALF_SPACE_K`` take the half-space closed form (:meth:`half_space_compliance`):
        there the base couples to the top through ``e^{−2 min(k, Re n)} < 1e−17`` for every
        ``s`` with ``arg s ≤ 150°`` (the inversion's nodes; ``Re n ≥ k/2`` there)."""
        k = np.asarray(k, dtype=float)
        s = np.asarray(s, dtype=complex)
        deep = k >= HALF_SPACE_K
        if not deep.any():
            return self._layer_compliance(k, s)
        if not deep.all() and np.all(np.diff(k) >= 0):   # sorted (a quadrature rule): split
            cut = int(np.argmax(deep))
            a, b = self._layer_compliance(k[:cut], s), self.half_space_compliance(k[cut:], s)
            return np.concatenate([a[0], b[0]]), np.concatenate([a[1], b[1]])
        Cy = np.empty(k.shape + s.shape, dtype=complex)
        Cx = np.empty_like(Cy)
        Cy[deep], Cx[deep] = self.half_space_compliance(k[deep], s)
        if (~deep).any():
            Cy[~deep], Cx[~deep] = self._layer_compliance(k[~deep], s)
        return Cy, Cx

    def half_space_compliance(self, k, s):
        """``(C_y, C_x)`` of the poroelastic half-space (the three modes anchored at the top),
        in closed form: with ``n = √(k² + s/D)``, ``M = λ + 2G``,

            drained: C_y = 1/(2Gk) + 1/(M(n + k) − 2Gk),        C_x = −1/(M(n + k) − 2Gk)
            sealed:  C_y = 1/(2Gk) + k/(Mn(n + k) − 2Gk²),     C_x = −k/(Mn(n + k) − 2Gk²)

        (``s → ∞``: ``1/(2Gk)``, no ``u_x``; ``s = 0``: ``(1 − ν)/(Gk)``, the drained half-space)."""
        k = np.asarray(k, dtype=float)
        s = np.asarray(s, dtype=complex)
        kk = k.reshape(k.shape + (1,) * s.ndim)
        n = np.sqrt(kk * kk + s[None] / self.D)
        G, M = self.G, self.M
        if self.sealed:
            extra = kk / (M * n * (n + kk) - 2.0 * G * kk * kk)
        else:
            extra = 1.0 / (M * (n + kk) - 2.0 * G * kk)
        return 1.0 / (2.0 * G * kk) + extra, -extra

    def _layer_compliance(self, k, s):
        """The 6×6 system by blocks: the three modes anchored at each boundary have closed-form
        values there (``z = 0``), so the base block is inverted in closed form, the top's 3×3
        Schur complement by Cramer's rule — vectorised over ``(k, s)``, every far-boundary
        value from the two exponentials ``e^{−k}`` and ``e^{−n}`` (the top modes at the base
        and the base modes at the top share them: ``E₁`` of one is ``−E₁`` of the other). The
        batched LAPACK solve of the whole 6×6 (:meth:`_layer_compliance_lapack`) gives the same
        to 1e−13 (tests/test_poroelastic.py), 20× slower."""
        kk = k.reshape(k.shape + (1,) * s.ndim)           # the Stokes values: k alone
        G, M, D = self.G, self.M, self.D
        sd = s[None] / D
        n = np.sqrt(kk * kk + sd)            # principal root: Re n > 0 off the negative axis
        d = sd / (n + kk)                    # n − k without cancellation
        ek = np.exp(-kk)
        em = np.expm1(-d)
        with np.errstate(divide="ignore", invalid="ignore"):
            E1 = em / d                          # (e^{−n} − e^{−k})/(n − k) over e^{−k}
        tiny = np.abs(d) < 1e-8                  # s → 0: the series −1 + d/2
        if tiny.any():
            E1 = np.where(tiny, -1.0 + 0.5 * d, E1)
        E1 = ek * E1
        en = ek * (1.0 + em)                                     # e^{−n}
        k2 = kk * kk
        ik = 1j * kk
        Q = M * n * (n + kk)                 # ∂p/∂y of a diffusive mode at its own boundary
        nE = n * E1 + ek
        # the top modes (e^{ky}, y e^{ky}, diffusive +) at the base: (u_x, u_y, ∂p/∂y)
        t_at_base = ((kk * ek, -ik * ek, 0.0),
                     ((1.0 - kk) * ek, ik * ek, -2j * G * k2 * ek),
                     (ik * E1, nE, Q * en))
        # the base modes (e^{−kz}, z e^{−kz}, diffusive −) at the top: (σ_xy, σ_yy, p, ∂p/∂y, u_x, u_y)
        b_at_top = ((2 * G * k2 * ek, 2j * G * k2 * ek, 0.0, 0.0, -kk * ek, -ik * ek),
                    (2 * G * (k2 - kk) * ek, 2j * G * k2 * ek, -2j * G * kk * ek,
                     2j * G * k2 * ek, (1.0 - kk) * ek, -ik * ek),
                    (2j * G * kk * nE, -2 * G * k2 * E1, -M * (n + kk) * en, Q * en, -ik * E1, nE))
        # Y = B_b⁻¹ T_b: B_b = [[−k, 1, 0], [−ik, 0, 1], [0, 2iGk², Q]] (rows u_x, u_y, ∂p/∂y
        # of the base modes at the base)
        inv_den = 1.0 / (1j * kk * (2.0 * G * k2 + Q))
        Y = []
        for r1, r2, r3 in t_at_base:
            y1 = (r3 - 2j * G * k2 * r1 - Q * r2) * inv_den
            Y.append((y1, r1 + kk * y1, r2 + ik * y1))
        pr = 3 if self.sealed else 2          # the top's third condition: ∂p/∂y or p
        # the top modes' own rows at the top (z = 0): σ_xy, σ_yy, then p or ∂p/∂y
        own = ((2 * G * k2, 2 * G * kk, 2j * G * kk), (-2j * G * k2, 0.0, 0.0),
               (0.0, -2j * G * k2, Q) if self.sealed else (0.0, -2j * G * kk, M * (n + kk)))
        rows = (0, 1, pr)
        S = [[own[ri][j] - (b_at_top[0][r] * Y[j][0] + b_at_top[1][r] * Y[j][1]
                            + b_at_top[2][r] * Y[j][2]) for j in range(3)]
             for ri, r in enumerate(rows)]
        # x_t = S⁻¹ e₂: the second column of the adjugate over the determinant
        c0 = S[0][2] * S[2][1] - S[0][1] * S[2][2]
        c1 = S[0][0] * S[2][2] - S[0][2] * S[2][0]
        c2 = S[0][1] * S[2][0] - S[0][0] * S[2][1]
        inv_det = 1.0 / (S[1][0] * c0 + S[1][1] * c1 + S[1][2] * c2)
        x_t = (c0 * inv_det, c1 * inv_det, c2 * inv_det)
        x_b = [-(Y[0][i] * x_t[0] + Y[1][i] * x_t[1] + Y[2][i] * x_t[2]) for i in range(3)]
        uy = -ik * x_t[0] + x_t[2] + sum(b_at_top[j][5] * x_b[j] for j in range(3))
        ux = kk * x_t[0] + x_t[1] + sum(b_at_top[j][4] * x_b[j] for j in range(3))
        return uy, ux / 1j

    def _layer_compliance_lapack(self, k, s):
        """The same 6×6 system assembled whole and solved by LAPACK (the check of the blocks)."""
        kk = k.reshape(k.shape + (1,) * s.ndim)
        ss = s[None]
        kk, ss = np.broadcast_arrays(kk, ss)
        G, M, D = self.G, self.M, self.D
        n = np.sqrt(kk * kk + ss / D)
        d = (ss / D) / (n + kk)
        top, base = np.zeros(kk.shape), np.full(kk.shape, -1.0)
        modes = []
        for kind, b, anchor in (("E", kk, 0.0), ("Z", kk, 0.0), ("E", -kk, -1.0), ("Z", -kk, -1.0)):
            modes.append((_stokes(kind, b, kk, top - anchor, G),
                          _stokes(kind, b, kk, base - anchor, G)))
        for sign, anchor in ((1, 0.0), (-1, -1.0)):
            modes.append((_diffusive(sign, kk, n, d, top - anchor, G, M),
                          _diffusive(sign, kk, n, d, base - anchor, G, M)))
        A = np.empty(kk.shape + (6, 6), dtype=complex)
        top_p = DP if self.sealed else P
        for j, (at_top, at_base) in enumerate(modes):
            A[..., 0, j] = at_top[SXY]
            A[..., 1, j] = at_top[SYY]
            A[..., 2, j] = at_top[top_p]
            A[..., 3, j] = at_base[UX]
            A[..., 4, j] = at_base[UY]
            A[..., 5, j] = at_base[DP]
        rhs = np.zeros(kk.shape + (6,), dtype=complex)
        rhs[..., 1] = 1.0
        x = _solve(A, rhs)
        uy = sum(x[..., j] * modes[j][0][UY] for j in range(6))
        ux = sum(x[..., j] * modes[j][0][UX] for j in range(6))
        return uy, ux / 1j

    def summary(self) -> dict:
        """For ``summary.json``."""
        return {"model": self.model, "G": self.G, "nu": self.nu, "D": self.D,
                "kappa": self.kappa, "lambda": self.lam, "top": self.top,
                "time_unit": "H^2/D when D = 1", "G0": self.G, "arms": []}
