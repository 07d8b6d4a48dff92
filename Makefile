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

.PHONY: setup run test test-all paper bench clean

setup:
	@bash scripts/bootstrap.sh

## make run: the main job — the paper's growth case, solved exactly; files under $(OUT)/
run: setup
	$(RIDGE) run configs/growth.toml --out $(OUT)/growth-fourier --force

## make test: the fast suite (seconds each), including the mpirun -n 2 checks
test: setup
	$(PYTEST) -q -m "not slow"

## make test-all: everything, including the long studies marked slow
test-all: setup
	$(PYTEST) -q

clean:
	rm -rf $(OUT) .pytest_cache
