"""The graded gmsh mesh: size law honoured, contact node present, groups named, bad input."""

import math

import numpy as np
import pytest

from meshes.options import MeshOptions, check_against_load
from ridge.config import load_config
from ridge.schema import ConfigError, parse_section

pytestmark = pytest.mark.fem
import gmsh  # noqa: E402  (installed by scripts/bootstrap.sh: a missing one is a failure)
from mpi4py import MPI  # noqa: E402


def _build(tmp_path, **kw):
    from meshes.builder import load_mesh

    opts = MeshOptions(**kw)
    return opts, load_mesh(MPI.COMM_WORLD, opts, 50.0, directory=tmp_path)


def _edges(mesh):
    from fem.compat import geometry_dofmap

    tri = geometry_dofmap(mesh)
    x = mesh.geometry.x[:, :2]
    p = x[tri]
    lengths = np.linalg.norm(np.roll(p, -1, axis=1) - p, axis=2)  # (cells, 3)
    centroid = p.mean(axis=1)
    return x, lengths, np.linalg.norm(centroid, axis=1)


@pytest.mark.parametrize("h_min", [2e-5, 1e-9])
def test_size_law_is_honoured_from_the_contact_point_to_the_cap(tmp_path, h_min):
    """h(d) = min(h_min + rate d, h_max): every cell's longest edge below twice the target at
    its centroid (measured ≤ 1.7) and above 0.3 of it (gmsh over-refines a little within
    ~100 h_min of the tip at h_min = 1e-9: measured 0.36; harmless),
    a node exactly at (0, 0) with edges of ~h_min there; h_min = 1e-9 (Fig 4d) must work."""
    opts, (mesh, _, _, groups, info) = _build(tmp_path, h_min=h_min, rate=0.3, h_max=0.5)
    x, lengths, dist = _edges(mesh)
    assert np.min(np.linalg.norm(x, axis=1)) == 0.0  # the contact node sits exactly there
    target = np.array([opts.size(d) for d in dist])
    ratio = lengths.max(axis=1) / target
    assert 0.3 < ratio.min() and ratio.max() < 2.0, (ratio.min(), ratio.max())
    assert h_min / 2 < info["h_smallest"] < 2 * h_min
    assert info["h_largest"] < 1.5 * opts.h_max
    assert info["min_angle_deg"] > 20.0
    assert {"top", "base", "ends", "layer"} <= set(groups)


def test_groups_cover_the_boundary_and_the_cache_is_reused(tmp_path):
    opts, (mesh, _, facets, groups, info) = _build(tmp_path, h_min=1e-4, rate=0.5, h_max=0.5)
    assert info["cached"] is False and info["file"].endswith(".msh")
    mesh.topology.create_connectivity(1, 0)
    f2v = mesh.topology.connectivity(1, 0)
    x = mesh.geometry.x
    for name, test in (("top", lambda p: np.allclose(p[:, 1], 0.0)),
                       ("base", lambda p: np.allclose(p[:, 1], -1.0)),
                       ("ends", lambda p: np.allclose(np.abs(p[:, 0]), 25.0))):
        ids = facets.indices[facets.values == groups[name]]
        assert len(ids) > 0, name
        for f in ids:
            assert test(x[f2v.links(f)]), name
    # the top runs from -L/2 to L/2 without a gap
    top = facets.indices[facets.values == groups["top"]]
    span = sum(abs(np.diff(x[f2v.links(f), 0])[0]) for f in top)
    assert span == pytest.approx(50.0, rel=1e-12)
    _, (_, _, _, _, info2) = _build(tmp_path, h_min=1e-4, rate=0.5, h_max=0.5)
    assert info2["cached"] is True and info2["cells"] == info["cells"]
    assert (tmp_path / info["file"].split("/")[-1]).with_suffix(".xdmf").exists()


@pytest.mark.parametrize("raw, fragment", [
    ({"h_min": 0.5, "h_max": 0.5}, "[mesh] h_min = 0.5: must be in (0, h_max) = (0, 0.5)"),
    ({"rate": 0.0}, "[mesh] rate = 0: must be in (0, inf)"),
    ({"rate": -1}, "[mesh] rate = -1: must be in (0, inf)"),
    ({"h_max": 2.0}, "[mesh] h_max = 2: must be in (0, 1]"),
    ({"algorithm": "quad"}, "[mesh] algorithm = 'quad': must be one of"),
])
def test_bad_mesh_parameters_fail_in_one_line(raw, fragment):
    with pytest.raises(ConfigError) as err:
        parse_section(MeshOptions, "mesh", raw)
    assert fragment in str(err.value) and "\n" not in str(err.value)


def test_bad_mesh_parameters_fail_through_the_config_loader():
    with pytest.raises(ConfigError, match=r"\[mesh\] h_min"):
        load_config(None, ['solver="fem"', "mesh.h_min=0.6"])


def test_h_min_against_the_load_width():
    """h_min ≥ m cannot resolve the load (error); h_min > m/5 is doubtful (warning)."""
    with pytest.raises(ConfigError, match=r"\[mesh\] h_min = 0.0001: must be in \(0, m\)"):
        check_against_load(MeshOptions(h_min=1e-4), m=1e-4, L=50.0)
    msgs = check_against_load(MeshOptions(h_min=5e-5), m=1e-4, L=50.0)
    assert len(msgs) == 1 and "m/5" in msgs[0]
    assert check_against_load(MeshOptions(), m=1e-4, L=50.0) == []
    o = MeshOptions()
    assert math.isclose(o.size(1.0), 2e-5 + 0.4e-3 + 0.2 * (1.0 - 1e-3))
    assert math.isclose(o.size(1e-4), 2e-5 + 0.4e-4) and o.size(10.0) == o.h_max
    assert math.isclose(MeshOptions(tip_radius=0.0).size(1.0), 0.2 + 2e-5)


def test_fem_create_refuses_bad_mesh_before_gmsh_runs(monkeypatch):
    import meshes.builder as builder
    from fem.solver import create

    def no_gmsh(*a, **k):  # pragma: no cover - reaching it is the failure
        raise AssertionError("gmsh ran")

    monkeypatch.setattr(builder, "build_msh", no_gmsh)
    cfg = load_config(None, ['solver="fem"', 'case="static"', "mesh.h_min=2e-4"])
    with pytest.raises(ConfigError, match=r"\[mesh\] h_min = 0.0002"):
        create(cfg, np.array([0.0]), None)
