"""Top-surface sampling: a sparse operator from the P2 displacement DOFs to the profile.

On a top facet ``[x_a, x_b]`` (``y = 0``) the Taylor–Hood displacement restricted to the edge is
the 1D quadratic through its three edge nodes (two vertices, the midpoint), so with the 1D
Lagrange basis ``ℓ_i`` of those nodes::

    u_x(x) = Σ ℓ_i(x) u_x,i    u_y(x) = Σ ℓ_i(x) u_y,i
    ∂x u_y(x) = Σ ℓ_i'(x) u_y,i    ∂x u_x(x) = Σ ℓ_i'(x) u_x,i

exactly (the tangential derivative on the flat top is ``∂x``). The rows are built once; each
step is one sparse matvec on the local (owned + ghost) array of the mixed solution.

Parallel: only facets of locally *owned* cells contribute (a boundary facet has one cell, so
every facet is counted by exactly one rank). A sample point on a mesh vertex lies on two facets;
both contribute with weight 1/2 (the derivative is the mean of the one-sided derivatives; the
values agree), with the number of facets per point counted globally. The partial sums are
added over ranks (``Allreduce``) so every rank holds the complete profile.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from mpi4py import MPI

__all__ = ["TopSampler"]

FIELDS = ("ux", "uy", "slope", "dux")


def _lagrange_1d(nodes: np.ndarray, x: np.ndarray):
    """Values and derivatives of the quadratic Lagrange basis on ``nodes`` (3,) at ``x``."""
    val = np.ones((len(x), 3))
    der = np.zeros((len(x), 3))
    for i in range(3):
        others = [j for j in range(3) if j != i]
        denom = np.prod([nodes[i] - nodes[j] for j in others])
        a, b = (x - nodes[others[0]]), (x - nodes[others[1]])
        val[:, i] = a * b / denom
        der[:, i] = (a + b) / denom
    return val, der


class TopSampler:
    """``sample(array) -> dict(ux, uy, slope, dux)`` at ``x`` on ``y = 0``, complete on all ranks."""

    def __init__(self, W, facet_tags, top_tag: int, x: np.ndarray):
        mesh = W.mesh
        comm = mesh.comm
        self.comm = comm
        self.x = np.asarray(x, dtype=float)
        n = len(self.x)
        tdim = mesh.topology.dim
        mesh.topology.create_connectivity(tdim - 1, tdim)
        f2c = mesh.topology.connectivity(tdim - 1, tdim)
        n_owned_cells = mesh.topology.index_map(tdim).size_local

        V, V_to_W = W.sub(0).collapse()
        V_to_W = np.asarray(V_to_W)
        node_xy = V.tabulate_dof_coordinates()[:, :2]
        bs = V.dofmap.index_map_bs
        span = float(np.ptp(mesh.geometry.x[:, 0])) if len(mesh.geometry.x) else 1.0
        span = comm.allreduce(span, op=MPI.MAX)
        ytol = 1e-12 * span

        rows, cols, vals = [], [], []
        count = np.zeros(n)
        facets = facet_tags.indices[facet_tags.values == top_tag]
        xs_sorted = np.argsort(self.x)
        xsort = self.x[xs_sorted]
        for f in facets:
            cell = f2c.links(f)[0]
            if cell >= n_owned_cells:
                continue
            cnodes = V.dofmap.cell_dofs(cell)
            on_top = [c for c in cnodes if abs(node_xy[c, 1]) <= ytol]
            if len(on_top) != 3:
                raise RuntimeError(f"top facet {f}: found {len(on_top)} P2 nodes on y = 0, expected 3")
            on_top = np.array(on_top)[np.argsort(node_xy[on_top, 0])]
            xn = node_xy[on_top, 0]
            tol = 1e-14 * span
            lo = np.searchsorted(xsort, xn[0] - tol, side="left")
            hi = np.searchsorted(xsort, xn[2] + tol, side="right")
            if hi <= lo:
                continue
            idx = xs_sorted[lo:hi]
            val, der = _lagrange_1d(xn, self.x[idx])
            count[idx] += 1
            wx = V_to_W[on_top * bs + 0]
            wy = V_to_W[on_top * bs + 1]
            for k, p in enumerate(idx):
                for i in range(3):
                    rows += [0 * n + p, 1 * n + p, 2 * n + p, 3 * n + p]
                    cols += [wx[i], wy[i], wy[i], wx[i]]
                    vals += [val[k, i], val[k, i], der[k, i], der[k, i]]
        total = np.zeros(n)
        comm.Allreduce(count, total, op=MPI.SUM)
        missing = np.nonzero(total == 0)[0]
        if len(missing):
            raise RuntimeError(f"{len(missing)} sample points lie on no top facet "
                               f"(first x = {self.x[missing[0]]:g}); are they inside (-L/2, L/2)?")
        rows = np.asarray(rows, dtype=np.int64)
        vals = np.asarray(vals) / total[rows % n]
        n_local = W.dofmap.index_map.size_local + W.dofmap.index_map.num_ghosts
        n_local *= W.dofmap.index_map_bs
        self.operator = sp.csr_matrix((vals, (rows, np.asarray(cols, dtype=np.int64))),
                                      shape=(4 * n, n_local))
        self._buffer = np.empty(4 * n)

    def sample(self, array: np.ndarray) -> dict[str, np.ndarray]:
        """Profile fields from the local array (owned + ghosts, ghosts up to date)."""
        local = self.operator @ array
        if self.comm.size > 1:
            self.comm.Allreduce(local, self._buffer, op=MPI.SUM)
            local = self._buffer.copy()
        n = len(self.x)
        return {name: local[i * n:(i + 1) * n] for i, name in enumerate(FIELDS)}
