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


def test_exit_codes_page_lists_the_codes_main_returns():
    page = ridge_book.exit_codes_markdown()
    codes = re.findall(r"^\| (\d+) \|", page, flags=re.M)
    assert codes == ["0", "1", "2", "74"]
    cli = (ROOT / "ridge" / "cli.py").read_text()
    for code in codes[1:]:
        assert f"return {code}" in cli    # main's own returns


@pytest.mark.parametrize("dist", ["sphinx", "myst-parser", "mdit-py-plugins", "nbsphinx"])
def test_the_environment_holds_what_the_book_stack_requires(dist):
    """`make docs` runs Debian's Sphinx and myst-parser in the venv, beside what pip installed for
    gmsh and pyvista: every versioned requirement of theirs must hold there. It did not on a new
    Debian 12 machine (pyvista -> cyclopts -> rich put markdown-it-py 4.4 beside myst-parser 0.18.1,
    which requires < 3.0, with a resolver ERROR in bootstrap's log), until scripts/bootstrap.sh
    held pip to these requirements in its constraints file."""
    import importlib.metadata as md
    from packaging.requirements import Requirement

    broken = []
    for line in md.requires(dist) or []:
        req = Requirement(line)
        if req.marker is not None or not req.specifier:
            continue
        try:
            version = md.version(req.name)
        except md.PackageNotFoundError:
            broken.append(f"{req.name} missing")
            continue
        if not req.specifier.contains(version, prereleases=True):
            broken.append(f"{req.name} {version} outside {req.specifier}")
    assert not broken, f"{dist} {md.version(dist)}: {broken}"
