"""The book's generated reference (docs/_ext/ridge_book.py) against the code it is generated from.

What a config accepts is asked of the validator itself: :func:`ridge.runner.config.parse_config` refuses an
unknown key naming the keys it allows, section by section (and model by model for
``[material]``). Every one of them must be in the reference page, and the page must list nothing
the validator refuses.
"""

import re
import sys
from pathlib import Path

import pytest

from ridge.runner.config import SECTIONS, parse_config
from ridge.problem.schema import ConfigError

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "_ext"))
import ridge_book  # noqa: E402

#: the solver that reads each solver section (the others are read by every solver)
SOLVER_OF = {"fourier": "fourier", "mesh": "fem", "fem": "fem", "finite": "fem", "bem": "bem"}
MATERIALS = ({"model": "zener"}, {"model": "prony", "arms": [[1.0, 1.0]]}, {"model": "power-law"},
             {"model": "poroelastic", "nu": 0.3, "D": 1.0})


def _allowed(message: str) -> list[str]:
    return [k.strip() for k in message.split("allowed keys:")[1].split(",")]


def accepted_keys() -> set[str]:
    """``[section] key`` (and top-level ``key``) of everything the validator accepts."""
    keys = set()
    with pytest.raises(ConfigError) as top:
        parse_config({"zz_unknown": 1})
    allowed = top.value.args[0].split("allowed:")[1]
    keys |= {k.strip() for k in allowed.split(",") if not k.strip().startswith("[")}
    sections = set(re.findall(r"\[(\w+)\]", allowed))
    assert sections == set(SECTIONS)
    for section in sorted(sections):
        for extra in MATERIALS if section == "material" else ({},):
            with pytest.raises(ConfigError) as exc:
                parse_config({section: {**extra, "zz_unknown": 1},
                              "solver": SOLVER_OF.get(section, "fourier")})
            keys |= {f"[{section}] {k}" for k in _allowed(exc.value.args[0])}
    return keys


def test_every_accepted_key_is_in_the_reference():
    page = ridge_book.config_markdown()
    listed = {k.label for k in ridge_book.config_keys()}
    accepted = accepted_keys()
    assert len(accepted) > 90    # the validator answered for every section (98 keys today)
    missing = sorted(k for k in accepted if f"| `{k}` |" not in page)
    assert not missing, f"accepted by the config but not in the reference: {missing}"
    assert not sorted(listed - accepted), "in the reference but refused by the config"


def test_reference_rows_carry_type_default_and_range():
    """Each row shows what the validating field says: e.g. [time] order is an integer, default
    2, in [1, 2]; [material] n (power law) in the open (0, 1)."""
    rows = {k.label: k for k in ridge_book.config_keys()}
    assert (rows["[time] order"].type, rows["[time] order"].default,
            rows["[time] order"].allowed) == ("integer", "2", "[1, 2]")
    assert rows["[material] n"].allowed == "(0, 1)"
    assert rows["[bem] method"].allowed.split(" · ")[0] == "recursion"
    for k in rows.values():
        assert k.doc, f"{k.label} has no meaning"


def test_the_studies_page_takes_its_speed_ups_from_the_committed_results():
    """docs/guide/studies.md states the measured speed-ups through the table ridge_book
    generates from results/dask/*.json: each row holds its JSON's medians and speed-ups, and the
    page's own prose types none (they had drifted from the JSON by a regeneration before)."""
    import json
    import statistics

    table = ridge_book.dask_speedup_markdown()
    for stem, what in ridge_book.DASK_SWEEPS:
        d = json.loads((ROOT / "results" / "dask" / f"{stem}.json").read_text())
        row = next(line for line in table.splitlines() if line.startswith(f"| {what} |"))
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[3] == f"{statistics.median(d['serial_s']):.1f} s"
        assert cells[4] == f"{statistics.median(d['parallel_s']):.1f} s"
        assert cells[6] == f"**{d['speedup_of_medians']:.2f}×**"
        assert cells[7] == f"{d['by_hand_speedup_of_medians']:.2f}×"
        assert cells[10] == ("yes" if d["history_identical"] else "**no**")
    page = (ROOT / "docs" / "guide" / "studies.md").read_text()
    assert "{include} generated/dask_speedup.md" in page
    typed = re.findall(r"\d\.\d+×", page)
    assert not typed, f"studies.md types speed-ups by hand: {typed}"


def test_the_studies_page_takes_the_suites_speed_up_from_the_committed_results():
    """The suite's row (results/dask/suite.json, scripts/bench_dask_suite.py): its medians,
    speed-up, bound and identity, re-derived here from the JSON."""
    import json
    import statistics

    d = json.loads((ROOT / "results" / "dask" / "suite.json").read_text())
    row = ridge_book.dask_suite_markdown().splitlines()[4]
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[0] == str(len(d["cases"])) and int(cells[0]) >= 19
    assert cells[3] == f"{statistics.median(d['serial_s']):.0f} s"
    assert cells[4] == f"{statistics.median(d['parallel_s']):.0f} s"
    assert cells[5] == f"**{statistics.median(d['serial_s']) / statistics.median(d['parallel_s']):.2f}×**"
    lpt = d["bounds"]["lpt_makespan_s"]
    assert max(d["bounds"].values()) >= lpt and d["bound_speedup"] <= d["workers"]
    assert cells[7] == ("yes" if d["references_identical"] else "**no**")
    assert "{include} generated/dask_suite.md" in (ROOT / "docs" / "guide" / "studies.md").read_text()


def test_exit_codes_page_lists_the_codes_main_returns():
    page = ridge_book.exit_codes_markdown()
    codes = re.findall(r"^\| (\d+) \|", page, flags=re.M)
    assert codes == ["0", "1", "2", "74"]
    cli = (ROOT / "ridge" / "cli.py").read_text()
    for code in codes[1:]:
        assert f"return {code}" in cli    # main's own returns


def test_the_environment_holds_what_the_project_and_its_book_stack_require():
    """Every requirement of ridge-toolkit holds where the tests run, and so does every requirement
    of those, down the whole tree: unconditional ones must be installed at a version they allow;
    an extra's ([fem], [docs], ...) must be, where its distribution is installed at all. `make
    docs` runs Debian's Sphinx and myst-parser (the [docs] extra) in the venv beside what pip
    installed for gmsh and pyvista, and on a new Debian 12 machine pyvista -> cyclopts -> rich put
    markdown-it-py 4.4 beside myst-parser 0.18.1, which requires < 3.0 (a resolver ERROR in
    bootstrap's log), until scripts/bootstrap.sh held pip to these requirements in its constraints
    file. On the pip stage (PyPI's FEniCSx wheel, no book stack) the same walk checks what pip
    installed for [fem,test,dask]. Debian's own packages outside this tree are not checked (Debian
    12's PyGObject declares pycairo, which python3-gi does not pull in)."""
    import importlib.metadata as md
    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name

    def installed(name):
        try:
            return md.version(name)
        except md.PackageNotFoundError:
            return None

    root = md.distribution("ridge-toolkit")
    extras = root.metadata.get_all("Provides-Extra") or []
    todo, seen, broken = [("ridge-toolkit", extras)], set(), []
    while todo:
        dist, with_extras = todo.pop()
        if canonicalize_name(dist) in seen:
            continue
        seen.add(canonicalize_name(dist))
        for line in md.requires(dist) or []:
            req = Requirement(line)
            envs = [{"extra": e} for e in ["", *with_extras]]
            if req.marker is not None and not any(req.marker.evaluate(e) for e in envs):
                continue
            optional = req.marker is not None and not req.marker.evaluate({"extra": ""})
            version = installed(req.name)
            if version is None:
                if not optional:
                    broken.append(f"{dist} requires {req}: {req.name} missing")
                continue
            if req.specifier and not req.specifier.contains(version, prereleases=True):
                broken.append(f"{dist} requires {req}: {req.name} is {version}")
            todo.append((req.name, sorted(req.extras)))
    assert len(seen) > 10, f"the walk reached only {sorted(seen)}"    # never passes on nothing
    assert not broken, "; ".join(broken)
