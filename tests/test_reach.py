"""Solvers outside their reach refuse, and the checks that guard the reach can fire
(issue 10, part 3). Each test here failed on the code before its fix."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from ridge.cli import main
from ridge.config import load_config
from ridge.driver import ValidityWatch, sample_points

ROOT = Path(__file__).resolve().parent.parent
GROWTH = ROOT / "configs" / "growth.toml"


def test_the_end_band_is_sampled_so_the_short_layer_warning_can_fire(tmp_path):
    """The layer-too-short check looks at ``L/2 − 1 ≤ |x| < L/2``; at ``L = 50`` the log grid
    had no point there, so the check could never fire. The exact solution at ``G = 1e−3``
    (elastocapillary length ``1/G = 1000 ≫ L``) has ``|u_x|`` at ``|x| = 24`` about 0.1 of the
    ridge height (measured: 0.105), a hundred times ``END_LIMIT``: the warning must appear; at
    ``G = 0.1`` the ratio is ``5e−7`` (measured), far below it: no warning."""
    for cfg_G, fires in ((1e-3, True), (0.1, False)):
        cfg = load_config(None, ['case="static"', f"G={cfg_G}"])
        x = np.abs(sample_points(cfg))
        assert np.any((x >= 24.0) & (x < 25.0))
        out = tmp_path / f"G{cfg_G:g}"
        assert main(["run", str(GROWTH), "--out", str(out), "--set", "case=static",
                     "--set", f"G={cfg_G}", "--quiet"]) == 0
        s = json.loads((out / "summary.json").read_text())
        ratio = s["validity"]["end_displacement_over_height"]
        assert (ratio > ValidityWatch.END_LIMIT) is fires, ratio
        assert any("too short" in w for w in s["warnings"]) is fires


def test_a_missing_optional_module_fails_loudly_naming_its_package(tmp_path, monkeypatch, capsys):
    """meshio's XDMF writer needs h5py, which Debian's python3-meshio only *recommends*: a fresh
    machine lacked it and the mesh builder recorded ``xdmf_error`` quietly. Now the run stops
    before meshing: one line naming the module and the package, exit 2, nothing written."""
    import sys

    monkeypatch.setitem(sys.modules, "h5py", None)  # import h5py now raises ImportError
    out = tmp_path / "never"
    cache = tmp_path / "cache"
    monkeypatch.setattr("meshes.builder.CACHE_DIR", cache)
    assert main(["run", str(GROWTH), "--out", str(out), "--set", "solver=fem",
                 "--set", "case=static", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "h5py" in err and "python3-h5py" in err, err
    assert not out.exists() and not cache.exists()
