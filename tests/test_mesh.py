"""The graded gmsh mesh: size law honoured, contact node present, groups named, bad input."""

import math
from pathlib import Path

import numpy as np
import pytest

from ridge.meshes.options import MeshOptions, check_against_load
from ridge.runner.config import load_config
from ridge.problem.schema import ConfigError, parse_section

pytestmark = pytest.mark.fem
import gmsh  # noqa: E402  (installed by scripts/bootstrap.sh: a missing one is a failure)
from mpi4py import MPI  # noqa: E402


def _build(tmp_path, **kw):
    from ridge.meshes.builder import load_mesh

    opts = MeshOptions(**kw).resolved(m=1e-4, G_max=100.1, degree=2)  # the paper's 0⁺
    return opts, load_mesh(MPI.COMM_WORLD, opts, 50.0, directory=tmp_path)


def _edges(mesh):
    from ridge.fem.compat import geometry_dofmap

    tri = geometry_dofmap(mesh)
    x = mesh.geometry.x[:, :2]
    p = x[tri]
    lengths = np.linalg.norm(np.roll(p, -1, axis=1) - p, axis=2)  # (cells, 3)
    centroid = p.mean(axis=1)
    return x, lengths, np.linalg.norm(centroid, axis=1)


@pytest.mark.parametrize("h_min", [2e-5, 1e-9])
def test_size_law_is_honoured_from_the_contact_point_to_the_cap(tmp_path, h_min):
    """The size law (ridge.meshes.options; load zone, tip zone, rate): every cell's longest edge below twice the target at
    its centroid (measured ≤ 1.7) and above 0.3 of it (gmsh over-refines a little within
    ~100 h_min of the tip at h_min = 1e-9: measured 0.36; harmless),
    a node exactly at (0, 0) with edges of ~h_min there; h_min = 1e-9 (Fig 4d) must work."""
    opts, (mesh, _, _, groups, info) = _build(tmp_path, h_min=h_min, rate=0.3, h_max=0.5,
                                              load_radius=10 * h_min)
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


def test_the_xdmf_export_is_atomic_beside_another_writer_of_the_same_mesh(tmp_path):
    """Two runs that build one cold-cached mesh at once (a sweep's first runs on two workers)
    both export its XDMF. Written in place, the second writer's HDF5 could not lock the ``.h5``
    the first held (``BlockingIOError: unable to lock file``; a run failed and Dask's retry hid
    it, costing a whole run). Here another process holds that lock throughout the export: the
    export must still succeed and leave a whole, readable pair and nothing else."""
    import subprocess
    import sys

    import meshio

    from ridge.meshes.builder import build_msh, cache_path, export_xdmf

    opts = MeshOptions(h_min=1e-3, rate=0.5, h_max=0.5).resolved(m=1e-4, G_max=100.1, degree=2)
    msh = cache_path(opts, 50.0, tmp_path)
    cells = build_msh(opts, 50.0, msh)["cells"]
    h5 = msh.with_suffix(".h5")
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, h5py, time\n"
         "f = h5py.File(sys.argv[1], 'w'); print('held', flush=True); time.sleep(60)", str(h5)],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        out = export_xdmf(msh)
    finally:
        holder.kill()
        holder.wait()
        holder.stdout.close()
    assert meshio.read(out).get_cells_type("triangle").shape == (cells, 3)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        msh.with_suffix(s).name for s in (".msh", ".xdmf", ".h5"))


def test_layered_strip_is_structured_layers_under_the_top(tmp_path):
    """``[mesh] top_h``: over |x| <= top_extent every node down to top_depth lies on one of the
    strip's lines y = 0, −y_1, …, −top_depth (the first top_h thick, growing by 1 + top_rate),
    each line carries the top's own columns, the top still spans the layer without a gap, and
    the cell estimate is within the tolerance of tests/test_reach.py's (measured 0.94)."""
    kw = dict(top_h=1e-4, top_extent=3.0, top_spread=0.3, top_rate=0.6)
    opts, (mesh, _, facets, groups, info) = _build(tmp_path, h_max=0.5, **kw)
    depths = opts.top_layers()
    assert depths[0] == pytest.approx(1e-4, rel=0.3) and depths[-1] == pytest.approx(opts.top_depth)
    assert np.all(np.diff(depths) > 0) and np.allclose(np.diff(depths)[1:] / np.diff(depths)[:-1], 1.6)
    x = mesh.geometry.x
    inside = (np.abs(x[:, 0]) <= 3.0 + 1e-12) & (x[:, 1] >= -opts.top_depth - 1e-12)
    lines = np.concatenate([[0.0], -depths])
    gap = np.min(np.abs(x[inside, 1][:, None] - lines[None, :]), axis=1)
    assert np.max(gap) < 1e-12
    columns = [np.sum(inside & np.isclose(x[:, 1], y, atol=1e-12)) for y in lines]
    assert len(set(columns)) == 1 and columns[0] > 20
    mesh.topology.create_connectivity(1, 0)
    f2v = mesh.topology.connectivity(1, 0)
    top = facets.indices[facets.values == groups["top"]]
    assert sum(abs(np.diff(x[f2v.links(f), 0])[0]) for f in top) == pytest.approx(50.0, rel=1e-12)
    assert all(np.allclose(x[f2v.links(f), 1], 0.0) for f in top)
    assert 0.75 < opts.estimated_cells(50.0) / info["cells"] < 1.33


def test_layered_strip_refusals():
    opts = MeshOptions(top_h=1e-4, top_extent=30.0).resolved(m=1e-4, G_max=100.1, degree=2)
    with pytest.raises(ConfigError, match=r"top_extent = 30: .* \(0, L/2\) = \(0, 25\)"):
        check_against_load(opts, 1e-4, 50.0)
    from ridge.meshes.builder import build_msh

    ok = MeshOptions(top_h=1e-4).resolved(m=1e-4, G_max=100.1, degree=2)
    with pytest.raises(ConfigError, match="plane strain only"):
        build_msh(ok, 50.0, Path("/nonexistent/never-written.msh"), axis=True)


@pytest.mark.parametrize("raw, fragment", [
    ({"h_min": 0.5, "h_max": 0.5}, "[mesh] h_min = 0.5: must be in (0, h_max) = (0, 0.5)"),
    ({"rate": 2.5}, "[mesh] rate = 2.5: must be in [0, 2]"),
    ({"rate": -1}, "[mesh] rate = -1: must be in [0, 2]"),
    ({"h_max": 2.0}, "[mesh] h_max = 2: must be in [0, 1]"),
    ({"h_min": 1e-13}, "[mesh] h_min = 1e-13: must be 0 (from the physics) or in [1e-12, 1)"),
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
    """h_min ≥ m cannot resolve the load (error); h_min > m/a_k (the degree's default: m/5
    for P2, m/3 for P3) is doubtful (warning); the defaults pass silently."""
    paper = dict(m=1e-4, G_max=100.1)
    with pytest.raises(ConfigError, match=r"\[mesh\] h_min = 0.0001: must be in \(0, m\)"):
        check_against_load(MeshOptions(h_min=1e-4).resolved(**paper), m=1e-4, L=50.0)
    msgs = check_against_load(MeshOptions(h_min=5e-5).resolved(**paper), m=1e-4, L=50.0)
    assert len(msgs) == 1 and "m/5" in msgs[0]
    assert check_against_load(MeshOptions(h_min=1e-4 / 3).resolved(**paper, degree=3),
                              m=1e-4, L=50.0, degree=3) == []
    msgs = check_against_load(MeshOptions(h_min=5e-5).resolved(**paper, degree=3), m=1e-4,
                              L=50.0, degree=3)   # P3's former m/2 (issue 17: 1.8e-4 at m/10)
    assert len(msgs) == 1 and "m/3" in msgs[0]
    for k in (2, 3):
        assert check_against_load(MeshOptions().resolved(**paper, degree=k), m=1e-4, L=50.0,
                                  degree=k) == []
    with pytest.raises(ValueError, match="not resolved"):
        check_against_load(MeshOptions(), m=1e-4, L=50.0)


@pytest.mark.parametrize("degree", [2, 3])
@pytest.mark.parametrize("m, G_max", [(1e-4, 100.1), (1e-7, 0.1), (1e-2, 1e4)])
def test_default_sizes_follow_the_physics(degree, m, G_max):
    """The defaults are computed from m, ℓ = 1/(2 G_max) and the degree (ridge.meshes.defaults), not
    fixed: uniform h_min = m/a over |d| ≤ c_l m, the tip zone ends at ℓ/c_t (never inside the
    load zone), and the law is continuous and non-decreasing from the contact point to h_max."""
    from ridge.meshes.defaults import SIZES

    c = SIZES[degree]
    o = MeshOptions().resolved(m=m, G_max=G_max, degree=degree)
    assert math.isclose(o.h_min, m / c["a"]) and math.isclose(o.load_radius, c["c_l"] * m)
    assert o.h_load == o.h_min
    ell = 1.0 / (2.0 * G_max)
    assert math.isclose(o.tip_radius, min(max(ell / c["c_t"], c["c_l"] * m), 0.5))
    assert (o.rate, o.tip_rate, o.h_max) == (c["rate"], c["tip_rate"], c["h_max"])
    # the elastocapillary zone (P3): c_e ℓ, never inside the tip zone; P2 has none
    assert math.isclose(o.ec_radius, min(max(c.get("c_e", 3.0) * ell, o.tip_radius), 0.5))
    assert o.ec_rate == c.get("ec_rate", c["rate"])
    d = np.concatenate([[0.0], np.geomspace(1e-3 * m, 50.0, 4000)])
    h = np.array([o.size(x) for x in d])
    assert np.all(h[d <= o.load_radius] == o.h_min)
    assert np.all(np.diff(h) >= 0) and h[-1] == o.h_max
    # continuous, Lipschitz with the larger rate: no jump anywhere
    assert np.all(np.diff(h) <= max(o.rate, o.tip_rate, o.ec_rate) * np.diff(d) * (1 + 1e-9))
    # inside the elastocapillary zone the law grows at ec_rate, beyond it at rate
    if o.ec_radius > 1.01 * o.tip_radius and o.ec_radius < 0.5 * o.h_max / o.rate:
        a, b = o.tip_radius * 1.001, o.ec_radius * 0.999
        assert math.isclose((o.size(b) - o.size(a)) / (b - a), o.ec_rate, rel_tol=1e-9)
        a, b = o.ec_radius * 1.001, o.ec_radius * 1.01
        assert math.isclose((o.size(b) - o.size(a)) / (b - a), o.rate, rel_tol=1e-9)
    # a short layer keeps >= 6 bulk elements along it (L = 3: check_against_load refuses L/4)
    assert MeshOptions().resolved(m=m, G_max=G_max, degree=degree, L=3.0).h_max == \
        min(c["h_max"], 0.5)
    # an explicit number is kept; a finer explicit h_min grades up to h_load in the load zone
    explicit = MeshOptions(rate=0.33).resolved(m=m, G_max=G_max, degree=degree)
    assert explicit.rate == 0.33 and explicit.ec_rate == 0.33   # no finer zone inside it
    fine = MeshOptions(h_min=o.h_min / 100).resolved(m=m, G_max=G_max, degree=degree)
    assert fine.h_load == o.h_load and fine.size(0.0) == o.h_min / 100
    assert fine.size(o.load_radius) == o.h_load


def test_fem_create_refuses_bad_mesh_before_gmsh_runs(monkeypatch):
    import ridge.meshes.builder as builder
    from ridge.fem.factory import create

    def no_gmsh(*a, **k):  # pragma: no cover - reaching it is the failure
        raise AssertionError("gmsh ran")

    monkeypatch.setattr(builder, "build_msh", no_gmsh)
    cfg = load_config(None, ['solver="fem"', 'case="static"', "mesh.h_min=2e-4"])
    with pytest.raises(ConfigError, match=r"\[mesh\] h_min = 0.0002"):
        create(cfg, np.array([0.0]), None)


def test_a_stepped_history_gets_the_stepped_law_and_a_modal_one_the_fine_law():
    """ridge.meshes.defaults.marches_in_steps: the paper's growth under the default ``"auto"`` (modal)
    and a static run get :data:`SIZES` (P3: the elastocapillary zone), the same growth asked to
    step — and a moving line, which always steps — :data:`STEPPED` (P3: the three-zone law whose
    spatial error the stepped time error still exceeds); an explicit number stays explicit."""
    from ridge.meshes.defaults import STEPPED, for_config
    from ridge.runner.config import parse_config
    from ridge.problem.loads import LoadSettings

    fem = {"solver": "fem", "fem": {"degree": 3}}
    modal = for_config(parse_config(fem))
    static = for_config(parse_config({**fem, "case": "static"}))
    step_cfg = parse_config({**fem, "time": {"method": "step"}})
    stepped = for_config(step_cfg)
    moving = for_config(step_cfg.replace(time=parse_config({}).time,
                                         loading=LoadSettings(velocity=0.1)))
    assert modal.ec_rate == 0.16 and modal.rate == 0.27 and static.ec_rate == 0.16
    for o in (stepped, moving):
        assert (o.rate, o.ec_rate, o.tip_rate) == (STEPPED[3]["rate"],) * 2 + (0.8,)
    assert modal.estimated_cells(50.0) > 1.5 * stepped.estimated_cells(50.0)
    explicit = for_config(parse_config({**fem, "mesh": {"rate": 0.3}}))
    assert explicit.rate == explicit.ec_rate == 0.3
    # an explicit ec_rate on a stepped run (whose law has no zone) still gets its zone, to 3ℓ
    zoned = for_config(parse_config({**fem, "time": {"method": "step"},
                                     "mesh": {"ec_rate": 0.1}}))
    ell = 1.0 / (2.0 * step_cfg.material.G0)
    assert zoned.ec_rate == 0.1 and math.isclose(zoned.ec_radius, 3.0 * ell)
    assert zoned.key(50.0)["ec_rate"] == 0.1


@pytest.mark.parametrize("degree", [2, 3])
def test_vectorised_sizes_are_the_size_law(degree):
    # MeshOptions.sizes (the cell estimate's) against the scalar law at every zone and border
    from ridge.meshes.defaults import for_config
    from ridge.runner.config import parse_config

    opts = for_config(parse_config({"solver": "fem", "fem": {"degree": degree}}))
    d = np.concatenate([[0.0, opts.load_radius, max(opts.tip_radius, opts.load_radius),
                         max(opts.ec_radius, opts.tip_radius, opts.load_radius)],
                        np.geomspace(1e-9, 30.0, 500)])
    assert np.array_equal(opts.sizes(d), [opts.size(float(v)) for v in d])


def test_the_cell_estimate_runs_on_a_numpy_without_trapz(monkeypatch):
    """numpy 2.4 removed ``np.trapz`` (deprecated since 2.0; Debian 13's numpy warned 360 times
    a suite): the estimate every FEM run's mesh check calls must not need it. numpy 2.4 on any
    numpy: ``trapz`` gone, ``trapezoid`` (its 2.0 name, which scipy's calls when present)
    there; the number is the trapezoid rule's either way, to 1e-12."""
    from scipy.integrate import trapezoid

    from ridge.runner.config import parse_config
    from ridge.meshes.defaults import for_config

    opts = for_config(parse_config({"solver": "fem"}))
    before = opts.estimated_cells(50.0)
    rule = getattr(np, "trapezoid", None) or np.trapz
    monkeypatch.setattr(np, "trapezoid", rule, raising=False)
    monkeypatch.delattr(np, "trapz", raising=False)
    after = opts.estimated_cells(50.0)
    assert math.isclose(after, before, rel_tol=1e-12)
    x = np.linspace(0.0, 1.0, 11)
    assert math.isclose(trapezoid(x**2, x), 0.335, rel_tol=1e-12)  # the rule itself: Σ h(f+f)/2
