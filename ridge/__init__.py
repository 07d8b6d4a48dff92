"""ridge: reference solutions of the visco-elastocapillary wetting ridge, and a verifier for yours.

Start here::

    import ridge
    res = ridge.run({"case": "growth", "solver": "bem", "time": {"t_end": 0.5}})  # -> Result
    res.history["uy_max"]                      # numpy arrays by column; res.profiles[t]["uy"]
    ridge.reference(res, t=[0.1], x=[0, 0.01]) # the exact solution at given times and points
    report = ridge.verify("my/result/folder")  # your code's output against the exact solution
    report.ok, print(report), report.parting() # the gate, the table, where the curves part

- :func:`run`, :func:`reference`, :func:`verify`, :class:`Result`: :mod:`ridge.api`;
- the result format another code writes (``run.toml``, ``history.csv``, ``profiles.csv``):
  :mod:`ridge.verification.format` (:func:`ridge.verification.format.write_result`), documented in ``docs/format.md``;
- for another project's tests: :func:`ridge.verification.testing.assert_ridge_matches`;
- the command line: ``ridge run | compare | converge | verify`` (:mod:`ridge.cli`).

Inside: parameters and cases (:mod:`ridge.problem.parameters`), the load (:mod:`ridge.problem.loads`), the time
grid (:mod:`ridge.time.timegrid`), the observables of a sampled surface profile
(:mod:`ridge.problem.observables`), the run configuration (:mod:`ridge.runner.config`), the solver interface
(:mod:`ridge.runner.solvers`), the driver and its outputs (:mod:`ridge.runner.driver`, :mod:`ridge.runner.output`).
The model: T.-S. Chan, Soft Matter 18, 7280 (2022), DOI 10.1039/D2SM00913G.
"""

import importlib.abc
import importlib.util
import sys
from pathlib import Path


class _CheckoutSolvers(importlib.abc.MetaPathFinder):
    """``ridge.exact``, ``ridge.fem``, ``ridge.meshes`` and ``ridge.bem`` of a source checkout
    that is imported as it is (its top on ``sys.path``, nothing installed, or a wheel installed
    beside it, as the pip stage's scripts see it): the repository's top folders ``exact/``,
    ``fem/``, ``meshes/``, ``bem_reference/``, as pyproject.toml's ``package-dir`` maps them in
    an install. Last on ``sys.meta_path``, so an install's own mapping wins."""

    def __init__(self, top: Path):
        self.top = top

    def find_spec(self, name, path=None, target=None):
        folder = CHECKOUT_FOLDERS.get(name)
        if folder is None:
            return None
        init = self.top / folder / "__init__.py"
        return importlib.util.spec_from_file_location(
            name, init, submodule_search_locations=[str(init.parent)])


#: the solver subpackages and their folders at the top of the repository (pyproject.toml)
CHECKOUT_FOLDERS = {"ridge.exact": "exact", "ridge.fem": "fem", "ridge.meshes": "meshes",
                    "ridge.bem": "bem_reference"}
_TOP = Path(__file__).resolve().parent.parent
if (_TOP / "pyproject.toml").is_file() and all((_TOP / f / "__init__.py").is_file()
                                               for f in CHECKOUT_FOLDERS.values()) and \
        not any(isinstance(f, _CheckoutSolvers) for f in sys.meta_path):
    sys.meta_path.append(_CheckoutSolvers(_TOP))

#: what ``import ridge`` offers, by the module that defines it, imported on first use
#: (PEP 562): ``import ridge.runner.workers`` — the ``ridge`` command's first step, which starts
#: the workers' server of a study (:mod:`ridge.__main__`) — costs 20 ms (mostly the standard
#: library's pathlib and importlib.util, ``python -X importtime``), not the 0.13 s of NumPy,
#: SciPy and the API
EXPORTS = {"Case": "ridge.problem.parameters", "Parameters": "ridge.problem.parameters",
           "ConfigError": "ridge.problem.schema", "Result": "ridge.api",
           "reference": "ridge.api", "run": "ridge.api", "verify": "ridge.api"}
__all__ = sorted(EXPORTS)


def __getattr__(name: str):
    module = EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'ridge' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(EXPORTS))


__version__ = "0.1.0"
