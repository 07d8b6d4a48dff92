# Two commands on a fresh Debian 12 machine, as root:  `make run`  and  `make test`.
# Each installs what is missing first (scripts/bootstrap.sh: apt, a venv, PyPI extras).

PY      := .venv/bin/python
RIDGE   := .venv/bin/ridge
PYTEST  := $(PY) -m pytest
OUT     ?= out

# OpenMPI refuses to run as root without these; tests and MPI targets need them.
export OMPI_ALLOW_RUN_AS_ROOT := 1
export OMPI_ALLOW_RUN_AS_ROOT_CONFIRM := 1
export OMPI_MCA_rmaps_base_oversubscribe := 1
# One thread per MPI rank: the machine has two cores.
export OMP_NUM_THREADS := 1

.PHONY: setup run test test-all paper bench converge clean
GROWTH  := configs/growth.toml

setup:
	@bash scripts/bootstrap.sh

## make run: the main job — the paper's growth case by the exact, FEM and BEM solvers, compared
run: setup
	$(RIDGE) run $(GROWTH) --out $(OUT)/growth/fourier --force
	$(RIDGE) run $(GROWTH) --out $(OUT)/growth/fem --force --set solver=fem
	$(RIDGE) run $(GROWTH) --out $(OUT)/growth/bem --force --set solver=bem
	$(RIDGE) compare $(OUT)/growth/fourier $(OUT)/growth/fem $(OUT)/growth/bem --out $(OUT)/growth/compare

## make test: the fast suite (seconds each), including the mpirun -n 2 checks
test: setup
	$(PYTEST) -q -m "not slow"

## make test-all: everything, including the long studies marked slow
test-all: setup
	$(PYTEST) -q

## make paper: every panel of the paper's Figs 2-6 and results/REPORT.md (about 10 minutes)
paper: setup
	$(PY) scripts/paper.py --out results --runs $(OUT)/paper-runs

## make bench: timings, FEM breakdown, BEM recursion vs history sum, accuracy-cost curves
bench: setup
	$(PY) scripts/bench.py

## make converge: the refinement studies of results/convergence/*.toml (several minutes)
converge: setup
	$(RIDGE) converge --force results/convergence/*.toml

clean:
	rm -rf $(OUT) .pytest_cache
