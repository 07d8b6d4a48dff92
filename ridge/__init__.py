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
  :mod:`ridge.format` (:func:`ridge.format.write_result`), documented in ``docs/format.md``;
- for another project's tests: :func:`ridge.testing.assert_ridge_matches`;
- the command line: ``ridge run | compare | converge | verify`` (:mod:`ridge.cli`).

Inside: parameters and cases (:mod:`ridge.parameters`), the load (:mod:`ridge.loads`), the time
grid (:mod:`ridge.timegrid`), the observables of a sampled surface profile
(:mod:`ridge.observables`), the run configuration (:mod:`ridge.config`), the solver interface
(:mod:`ridge.solvers`), the driver and its outputs (:mod:`ridge.driver`, :mod:`ridge.output`).
The model: T.-S. Chan, Soft Matter 18, 7280 (2022), DOI 10.1039/D2SM00913G.
"""

from .parameters import Case, Parameters  # noqa: F401
from .schema import ConfigError  # noqa: F401
from .api import Result, reference, run, verify  # noqa: F401,E402

__version__ = "0.1.0"
