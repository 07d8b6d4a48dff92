"""The ``ridge`` command (``python -m ridge``, and the ``ridge`` script pyproject.toml installs).

Its first step, before anything of its own is imported: a command line that runs a study on
``--workers N`` starts the workers' server (:mod:`ridge.runner.workers`), whose imports then run
beside this process's while it imports the command line (:mod:`ridge.cli`, 0.26 s) and reads
the study; the cluster's workers wait on that server.
"""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    from ridge.runner.workers import start_worker_server, wants_workers

    if wants_workers(sys.argv[1:] if argv is None else argv):
        start_worker_server()
    from ridge.cli import main as cli

    return cli(argv)


if __name__ == "__main__":
    sys.exit(main())
