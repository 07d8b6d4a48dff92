"""Nothing lost on interruption: a crashed run keeps its finished steps and --resume ends with
the same files as an uninterrupted run."""

import json
from pathlib import Path

import pytest

from ridge.cli import main

ROOT = Path(__file__).resolve().parent.parent
GROWTH = ROOT / "configs" / "growth.toml"
ARGS = ["--set", "time.t_end=1.0", "--set", "output.snapshots=[0.0, 0.1, 1.0]",
        "--set", "output.checkpoint_every=40", "--quiet"]


@pytest.mark.parametrize("solver", [
    ["--set", "solver=fourier"], ["--set", "solver=bem"],
    ["--set", "solver=bem", "--set", "bem.method=history"],
    ["--set", "solver=bem", "--set", "bem.method=history-kernel"],
    pytest.param(["--set", "solver=fem", "--set", "output.fields=false"], marks=pytest.mark.fem),
], ids=["fourier", "bem", "bem-history", "bem-history-kernel", "fem"])
def test_crash_keeps_steps_and_resume_reproduces_the_run(tmp_path, monkeypatch, solver):
    """Resumed = uninterrupted, byte for byte: the state is restored exactly and every
    factorisation is recomputed from the same matrix."""
    ref, cut = tmp_path / "ref", tmp_path / "cut"
    assert main(["run", str(GROWTH), "--out", str(ref), *ARGS, *solver]) == 0
    monkeypatch.setenv("RIDGE_INJECT_FAULT", "0:130")
    with pytest.raises(RuntimeError, match="injected fault"):
        main(["run", str(GROWTH), "--out", str(cut), *ARGS, *solver])
    part = (cut / "history.csv.part").read_text().splitlines()
    assert len(part) == 1 + 130  # header + steps 0…129, every finished step
    assert not (cut / "history.csv").exists() and not (cut / "summary.json").exists()
    assert (cut / "checkpoint.rank0of1.npz").exists()
    monkeypatch.delenv("RIDGE_INJECT_FAULT")
    assert main(["run", str(GROWTH), "--out", str(cut), *ARGS, *solver, "--resume"]) == 0
    for name in ("history.csv", "profiles.csv"):
        assert (cut / name).read_text() == (ref / name).read_text()
    s = json.loads((cut / "summary.json").read_text())
    r = json.loads((ref / "summary.json").read_text())
    assert s["resumed_from_step"] == 120 and s["final"] == r["final"]
    assert s["late_time_rate"] == r["late_time_rate"]
    assert not list(cut.glob("*.part")) and not list(cut.glob("checkpoint*"))


def test_resume_refuses_a_finished_or_foreign_run(tmp_path, capsys):
    out = tmp_path / "done"
    assert main(["run", str(GROWTH), "--out", str(out), *ARGS]) == 0
    assert main(["run", str(GROWTH), "--out", str(out), *ARGS, "--resume"]) == 2
    assert "finished run" in capsys.readouterr().err
    assert main(["run", str(GROWTH), "--out", str(out), *ARGS, "--resume",
                 "--set", "material.G=0.2"]) == 2
    assert "config differs" in capsys.readouterr().err
    assert main(["run", str(GROWTH), "--out", str(tmp_path / "none"), *ARGS, "--resume"]) == 2
