"""The inverse Laplace transforms of ``ridge.exact.talbot`` against closed forms, and the two
contours against each other on the poroelastic layer's compliance.

- Talbot's contour, one per time (``N = 24``): ~1e-14 on transforms with a pole, a branch point
  and a stiff pole (the error ``e^{-1.358 N}`` ≈ 7e-15, times the contour's round-off
  amplification; 1e-13 allowed);
- the windowed hyperbola (one contour for ``t ∈ [t0, 10 t0]``, 32 nodes): 2e-14 … 5e-14
  measured on the same transforms; 1e-13 allowed;
- on the poroelastic layer (a branch cut along the negative axis, no closed form in time) the
  two independent inversions agree to 1e-12 relative over six decades of time (1e-10 at
  ``k = 0.05``, where the compliance's own round-off is 1e-11).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import erfcx

from ridge.exact.talbot import (WINDOW, hyperbola_nodes, invert, talbot_nodes, window_nodes,
                                windows)

#: (F(s), f(t)): a pole, a stiff pole (a fast arm), a branch point (diffusion, 1/√s (√s + a))
PAIRS = {
    "pole": (lambda s: 1.0 / (s + 1.0), lambda t: np.exp(-t)),
    "stiff pole": (lambda s: 1.0 / (s * (s + 1e4)), lambda t: -np.expm1(-1e4 * t) / 1e4),
    "branch point": (lambda s: 1.0 / (np.sqrt(s) * (np.sqrt(s) + 3.0)),
                     lambda t: erfcx(3.0 * np.sqrt(t))),
}
TIMES = np.geomspace(1e-5, 10.0, 61)


def _hyperbola(F, t):
    out = np.empty(len(t))
    for sel in windows(t):
        s, w = hyperbola_nodes(t[sel])
        out[sel] = np.real(w @ F(s))
    return out


@pytest.mark.parametrize("contour", ["talbot per time", "windowed hyperbola"])
@pytest.mark.parametrize("name", sorted(PAIRS))
def test_both_contours_against_closed_forms(name, contour):
    F, f = PAIRS[name]
    exact = f(TIMES)
    inverse = invert(F, TIMES) if contour == "talbot per time" else _hyperbola(F, TIMES)
    err = np.abs(inverse - exact) / np.max(np.abs(exact))
    assert err.max() < 1e-13, err.max()


def test_windows_cover_every_time_once_within_the_ratio():
    t = np.random.default_rng(3).permutation(np.geomspace(1e-6, 1e3, 200))
    parts = windows(t)
    assert sorted(np.concatenate(parts).tolist()) == list(range(len(t)))
    for sel in parts:
        assert t[sel].max() <= WINDOW * t[sel].min()
    assert len(parts) == math.ceil(math.log10(1e3 / 1e-6))   # ratio 10: one a decade
    with pytest.raises(ValueError, match="split it"):
        hyperbola_nodes(np.array([1.0, 11.0]))
    assert window_nodes(24) == 32 and window_nodes(36) == 48
    s, _ = hyperbola_nodes(np.array([1.0, 10.0]), 48)
    # the poroelastic half-space cut (Re n ≥ k/2) holds for arg s ≤ 150°
    assert np.degrees(np.angle(s)).max() < 150.0


def test_the_two_contours_agree_on_the_poroelastic_layer():
    """Both invert ``C_y/(s (1 + k² C_y))`` of the drained and the sealed layer: independent
    nodes (Talbot's scale with each ``t``, the hyperbola's with the window)."""
    from ridge.problem.poroelastic import Poroelastic

    k = np.array([0.05, 0.5, 3.0, 20.0])
    for top in ("drained", "sealed"):
        mat = Poroelastic(0.1, 0.3, 1.0, top)

        def F(s):
            Cy, _ = mat.surface_compliance(k, s)
            return Cy / (s[None] * (1.0 + (k * k)[(slice(None),) + (None,) * s.ndim] * Cy))

        s, w = talbot_nodes(TIMES, 24)
        per_time = np.real(np.sum(w[None] * F(s), axis=-1))
        windowed = np.empty_like(per_time)
        for sel in windows(TIMES):
            s, w = hyperbola_nodes(TIMES[sel])
            windowed[:, sel] = np.real(F(s) @ w.T)
        err = np.max(np.abs(windowed - per_time) / np.max(np.abs(per_time), axis=1,
                                                            keepdims=True), axis=1)
        # k = 0.05: the compliance itself carries ~1e-11 there (its 6×6 system loses ~1/k³;
        # Talbot's 24 and 36 nodes differ by as much), which both inversions see
        assert err[0] < 1e-10 and err[1:].max() < 1e-12, (top, err)
