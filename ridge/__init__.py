"""ridge: the problem core shared by every solver of the visco-elastocapillary ridge.

Parameters and cases (:mod:`ridge.parameters`), the load (:mod:`ridge.loads`), the time grid
(:mod:`ridge.timegrid`), the observables of a sampled surface profile (:mod:`ridge.observables`),
the run configuration (:mod:`ridge.config`), the solver interface (:mod:`ridge.solvers`), the run
driver and its outputs (:mod:`ridge.driver`, :mod:`ridge.output`) and the ``ridge`` command
(:mod:`ridge.cli`).
"""

from .parameters import Case, Parameters  # noqa: F401
from .schema import ConfigError  # noqa: F401

__version__ = "0.1.0"
