"""Surface response of an incompressible layer on a rigid base, mode by mode (docs/theory/exact.md).

For a layer of thickness ``H = 1`` and shear modulus ``μ`` loaded by a normal surface traction
``σ̂(k)`` and no shear (transform ``û(k) = ∫ u e^{−ikx} dx``), the surface displacements are

    û_y = σ̂ K(k) / (2 μ k),       K(q) = (sinh 2q − 2q) / (cosh 2q + 2q² + 1)
    û_x = i R(k) û_y,             R(q) = 2q² / (sinh 2q − 2q)

(``K → 1``: half-space; ``K ≈ 2q³/3``: thin film). The derivation is the classical
Papkovich–Neuber/stream-function solution of plane incompressible elasticity in a strip; see
e.g. Style & Dufresne, Soft Matter 8, 7177 (2012), DOI 10.1039/C2SM25540E, for the same
kernel written for the compressible case, which reduces to this one at ν = 1/2.

With the solid surface tension the traction is ``σ̂ = f̂ − γs k² û_y`` (``γs = 1``). Writing the
surface stiffness ``c(k) = 2k/K(k)``, the Zener solid (modulus ``G + G1 e^{−t/τ}``) answers a
step of the load ``f̂`` with a single exponential per mode:

    û_y(k, t) = f̂ [A∞ + (A0 − A∞) e^{−λ t}],
    A0 = 1/(c (G+G1) + k²),   A∞ = 1/(c G + k²),
    λ  = (G1/η) (c G + k²) / (c (G+G1) + k²).

All functions are vectorised, evaluated without overflow for large ``q`` (through
``e^{−2q}``) and without cancellation for small ``q`` (through the series of ``sinh z − z``).
"""

from __future__ import annotations

import numpy as np

from ridge.problem.parameters import Parameters
from ridge.time.zener import JUMP, zener_step


def march(grid, arms, order, advance, u_before, h, store) -> None:
    """The time loop of a per-mode arm recursion (the scalar one here, the 2×2 one of
    :mod:`ridge.exact.shuttleworth`): the load's jump from ``u_before`` first, then every step
    of ``grid`` with the arms' :func:`ridge.time.zener.zener_step` coefficients of ``order``;
    ``advance(u, u_old, h, zs) -> (u_new, h_new)`` is the step, ``store(u, j)`` keeps level j."""
    u, h = advance(u_before, u_before, h, [JUMP] * len(arms))
    store(u, 0)
    u_old, dt_prev = u, None
    for step in grid.steps():
        zs = [zener_step(step.dt, a.tau, dt_prev, order) for a in arms]
        u_new, h = advance(u, u_old, h, zs)
        u_old, u = u, u_new
        dt_prev = step.dt
        store(u, step.index)

__all__ = ["sinh_minus_identity", "K", "R", "stiffness", "ModalResponse"]

_SERIES_TERMS = 12  # z < 1: Σ z^(2j+1)/(2j+1)!, j = 1…12, truncation < 1e-30


def sinh_minus_identity(z):
    """``sinh z − z`` for ``z ≥ 0`` without cancellation at small ``z``."""
    z = np.asarray(z, dtype=float)
    out = np.empty_like(z)
    small = z < 1.0
    zs = z[small]
    term = zs ** 3 / 6.0
    total = term.copy()
    for j in range(2, _SERIES_TERMS + 1):
        term = term * zs * zs / ((2 * j) * (2 * j + 1))
        total += term
    out[small] = total
    out[~small] = np.sinh(z[~small]) - z[~small]
    return out


def K(q):
    """Layer compliance factor ``(sinh 2q − 2q)/(cosh 2q + 2q² + 1)``, ``q = kH``."""
    z = 2.0 * np.abs(np.asarray(q, dtype=float))
    out = np.empty_like(z)
    small = z < 1.0
    zs = z[small]
    out[small] = sinh_minus_identity(zs) / (np.cosh(zs) + 0.5 * zs ** 2 + 1.0)
    zl = z[~small]
    e = np.exp(-zl)  # multiply through by 2 e^{−z}: no overflow at any q
    out[~small] = (1.0 - e * e - 2.0 * zl * e) / (1.0 + e * e + (zl ** 2 + 2.0) * e)
    return out


def R(q):
    """Ratio ``û_x / (i û_y) = 2q²/(sinh 2q − 2q)``: ``≈ 3/(2q)`` for small ``q``, ``→ 0`` large."""
    z = 2.0 * np.abs(np.asarray(q, dtype=float))
    out = np.empty_like(z)
    small = z < 1.0
    out[small] = 0.5 * z[small] ** 2 / sinh_minus_identity(z[small])
    zl = z[~small]
    e = np.exp(-zl)
    out[~small] = zl ** 2 * e / (1.0 - e * e - 2.0 * zl * e)
    return out


def stiffness(k):
    """``c(k) = 2k/K(k)``: normal surface traction per unit modulus and unit ``û_y``."""
    k = np.asarray(k, dtype=float)
    return 2.0 * k / K(k)


class ModalResponse:
    """``A0``, ``A∞`` and the step response at the wavenumbers ``k`` for the parameters ``p`` and
    a :class:`ridge.problem.material.Material` (default: the Zener of ``p``).

    A mode answers a unit step of the load with ``û_y/f̂ = L⁻¹[1/(s g(s))]``,
    ``g(s) = c μ(s) + k²`` (docs/theory/materials.md), evaluated

    - ``zener``: one exponential, rate ``λ`` (docs/theory/exact.md);
    - ``prony``: ``A∞ + Σ_j e^{s_j t}/(s_j g'(s_j))`` over the ``N`` roots of ``g``. With
      ``a_i = 1/τ_i``, ``g(s) = c G0 + k² − Σ w_i/(s + a_i)``, ``w_i = c G_i a_i``: the secular
      equation of the symmetric rank-one update ``diag(−a) + z zᵀ/(c G0 + k²)``,
      ``z_i = √w_i`` (Golub, *SIAM Rev.* 15, 318 (1973), DOI 10.1137/1015032), so the roots
      are its eigenvalues — real, one in each gap between the ``−a_i`` and one in
      ``(−a_min, 0)`` — polished by two Newton steps on ``g``;
    - ``power-law``, or ``talbot=True`` for any model: the inverse Laplace transform of
      ``1/(s g(s))`` on Weideman's contour (:mod:`ridge.exact.talbot`), with the exact ``μ(s)``;
    - a material that is not a modulus times this kernel brings its own layer response,
      ``material.surface_compliance(k, s) -> (C_y, C_x)`` (the poroelastic layer,
      :mod:`ridge.problem.poroelastic`): the transform is ``C_y/(s (1 + k² C_y))`` (and
      ``C_x/(s (1 + k² C_y))`` for ``u_x``, whose ratio to ``u_y`` then depends on time),
      inverted on the same contour; ``0⁺`` and ``∞`` from its ``instant_compliance`` and
      ``drained_compliance``.
    """

    def __init__(self, p: Parameters, k, material=None, talbot_nodes: int = 24,
                 talbot: bool = False):
        from ridge.problem.material import Material

        self.p = p
        self.material = mat = material if material is not None else Material.zener(p.G, p.G1)
        self.k = k = np.asarray(k, dtype=float)
        self.talbot_nodes = talbot_nodes
        self.talbot = talbot or not mat.exact_arms
        c = stiffness(k)
        tension = k * k  # γs k², γs = 1
        self.c = c
        self.compliance = getattr(mat, "surface_compliance", None)  # its own layer response
        self._x_cache = None
        if self.compliance is not None:
            self.talbot = True
            (C0, C0x), (Ci, Cix) = mat.instant_compliance(k), mat.drained_compliance(k)
            self.A0, self.Ainf = C0 / (1.0 + tension * C0), Ci / (1.0 + tension * Ci)
            self.Ax0, self.Axinf = C0x / (1.0 + tension * C0), Cix / (1.0 + tension * Ci)
        elif mat.model == "zener":  # the paper's closed form, as it always was
            G, G1 = mat.G_inf, mat.arms[0].G
            self.A0 = 1.0 / (c * (G + G1) + tension)
            self.Ainf = 1.0 / (c * G + tension)
            self.rate = (G1 / G) * (c * G + tension) / (c * (G + G1) + tension)
        else:
            with np.errstate(divide="ignore"):
                self.A0 = 1.0 / (c * mat.G0_exact + tension)   # power law: 0 (G0 = inf)
            self.Ainf = 1.0 / (c * mat.G_inf + tension)
        self.R = R(k)
        self._poles = None

    # --- closed forms ----------------------------------------------------------------------
    def poles(self):
        """Roots ``s_j < 0`` of ``g`` and residues ``1/(s_j g'(s_j))``, shape ``(len(k), N)``:
        the modes of :func:`ridge.time.modal.step_poles` with ``κ = c(k)``, ``σ = γs k²``."""
        if self._poles is None:
            from ridge.time.modal import step_poles

            self._poles = step_poles(self.material, self.c, self.k ** 2)
        return self._poles

    def step_response(self, t):
        """``û_y / f̂`` after a unit step of the load at ``t = 0``: shape ``(len(k), len(t))``.

        ``t = 0`` is ``0⁺`` (``A0``); ``t = inf`` is the relaxed ``A∞``."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self.talbot:
            return self.laplace_response(t)
        finite = np.where(np.isinf(t), 0.0, t)
        if self.material.model == "zener":
            with np.errstate(over="ignore"):
                decay = np.exp(-np.outer(self.rate, finite))
            decay[:, np.isinf(t)] = 0.0
            return self.Ainf[:, None] + (self.A0 - self.Ainf)[:, None] * decay
        s, r = self.poles()
        out = np.empty((len(self.k), len(t)))
        for j, tj in enumerate(finite):
            out[:, j] = self.Ainf + (np.sum(r * np.exp(s * tj), axis=1) if np.isfinite(t[j])
                                     else 0.0)
        return out

    def x_step_response(self, t):
        """``û_x/(i f̂)`` after a unit step of the load, shape ``(len(k), len(t))``: ``R`` times
        :meth:`step_response` for a modulus times the incompressible kernel; its own inversion
        for a material with its own layer response (computed with ``u_y``'s, cached)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self.compliance is None:
            return self.R[:, None] * self.step_response(t)
        if self._x_cache is None or not np.array_equal(self._x_cache[0], t):
            self.laplace_response(t)
        return self._x_cache[1]

    def laplace_response(self, t, chunk: int = 32):
        """The step response by numerical inversion of ``1/(s (c μ(s) + k²))`` (exact ``μ``),
        or of ``C_y/(s (1 + k² C_y))`` for a material with its own ``surface_compliance``."""
        from .talbot import talbot_nodes

        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self.compliance is not None:
            return self._compliance_response(t)
        out = np.empty((len(self.k), len(t)))
        out[:, t == 0] = self.A0[:, None]
        out[:, np.isinf(t)] = self.Ainf[:, None]
        idx = np.flatnonzero((t > 0) & np.isfinite(t))
        c, k2 = self.c[:, None, None], (self.k ** 2)[:, None, None]
        for lo in range(0, len(idx), chunk):
            sel = idx[lo:lo + chunk]
            s, w = talbot_nodes(t[sel], self.talbot_nodes)
            mu = self.material.mu(s)[None]
            out[:, sel] = np.real(np.sum(w[None] / (s[None] * (c * mu + k2)), axis=-1))
        return out

    def _compliance_response(self, t):
        """``u_y`` and ``u_x`` step responses of a material's own ``C(k, s)``: one hyperbolic
        contour per window of times ``[t0, 10 t0]`` (:func:`ridge.exact.talbot.hyperbola_nodes`
        with ``4/3`` of ``talbot_nodes``, 32 evaluations of ``C`` a window: the 487 times of
        ``configs/poroelastic_growth.toml``, six windows, cost 192, where Talbot's contour per
        time cost 5844)."""
        from .talbot import hyperbola_nodes, window_nodes, windows

        out = np.empty((len(self.k), len(t)))
        out_x = np.empty_like(out)
        for arr, a0, ainf in ((out, self.A0, self.Ainf), (out_x, self.Ax0, self.Axinf)):
            arr[:, t == 0] = a0[:, None]
            arr[:, np.isinf(t)] = ainf[:, None]
        idx = np.flatnonzero((t > 0) & np.isfinite(t))
        k2 = (self.k ** 2)[:, None]
        for sel in (idx[w] for w in windows(t[idx])):
            s, w = hyperbola_nodes(t[sel], window_nodes(self.talbot_nodes))   # (N,), (n_t, N)
            Cy, Cx = self.compliance(self.k, s)                                # (n_k, N)
            g = 1.0 / (s[None] * (1.0 + k2 * Cy))
            out[:, sel] = np.real((g * Cy) @ w.T)
            out_x[:, sel] = np.real((g * Cx) @ w.T)
        self._x_cache = (t.copy(), out_x)
        return out

    def recursion_response(self, grid, decay: bool = False, order: int = 2):
        """``û_y / f̂`` under the time-discrete recursion of the arms on ``grid``
        (:mod:`ridge.time.zener`; a power law's arms are its Prony fit).

        Each mode obeys the recursion the FEM and BEM apply to their fields, arm by arm,

            ĥ_{i,n+1} = e_i ĥ_{i,n} + G_i (b_new,i (û_{n+1} − û_n) + b_old,i (û_n − û_{n−1})),
            c (G∞ û_{n+1} + Σ_i ĥ_{i,n+1}) + k² û_{n+1} = f̂_{n+1},

        so its difference from :meth:`step_response` is the time-discretisation error alone.
        Growth starts from rest; decay (``decay=True``: load removed) from the relaxed state
        ``û = A∞``, ``ĥ_i = 0``. Returns shape ``(len(k), 1 + grid.n_steps)``.
        """
        mat, c, k2 = self.material, self.c, self.k ** 2
        G_inf, arms = mat.G_inf, mat.arms
        out = np.empty((len(self.k), 1 + grid.n_steps))
        force = 0.0 if decay else 1.0
        u_before = self.Ainf.copy() if decay else np.zeros_like(self.k)
        h = [np.zeros_like(self.k) for _ in arms]

        def advance(u, u_old, h, zs):
            """Solve the step for û_{n+1}, then update every ĥ_i."""
            part = [z.decay * hi + a.G * (z.b_old * (u - u_old) - z.b_new * u)
                    for a, z, hi in zip(arms, zs, h)]
            hist = part[0]
            for extra in part[1:]:
                hist = hist + extra
            mu = G_inf
            for a, z in zip(arms, zs):
                mu = mu + a.G * z.b_new
            u_new = (force - c * hist) / (c * mu + k2)
            return u_new, [pi + a.G * z.b_new * u_new for a, z, pi in zip(arms, zs, part)]

        def store(u, j):
            out[:, j] = u

        march(grid, arms, order, advance, u_before, h, store)
        return out
