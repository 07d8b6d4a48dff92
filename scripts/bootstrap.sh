#!/usr/bin/env bash
# Install everything the project needs on a fresh Debian 12 or 13 machine, as root, idempotently.
#
#   1. Debian packages: FEniCSx (dolfinx 0.5.2 on Debian 12, 0.9.0 on Debian 13; ufl,
#      petsc4py, MUMPS, Open MPI) and the scientific Python stack, plus the shared libraries
#      the PyPI gmsh/vtk wheels link to, and OpenBLAS: without it Debian resolves numpy's and
#      scipy's libblas.so.3/liblapack.so.3 to the reference (netlib) libraries; installing
#      libopenblas0-pthread switches the alternatives to it (check: ridge.runner.blas.blas_info(),
#      recorded in every summary.json as "blas"). Its threads follow OPENBLAS_NUM_THREADS,
#      else OMP_NUM_THREADS (the Makefile sets 1 for the tests).
#   2. A virtual environment that sees Debian's packages (--system-site-packages).
#   3. From PyPI only what Debian lacks or has too old, at pinned versions: gmsh (Debian 12
#      has 4.8; Debian 13's python3-gmsh 4.13 would do, but one pinned gmsh on every release
#      makes the same mesh from the same [mesh] settings, so runs on different FEniCSx
#      releases are comparable and share mesh-cache keys) and pyvista (not in Debian 12),
#      under a constraints file pinning Debian's numpy, scipy, petsc4py, mpi4py and
#      matplotlib, so pip can never replace them, and holding what pip adds (markdown-it-py,
#      via pyvista's CLI) to what Debian's Sphinx and myst-parser require.
#   4. The project itself, editable, for the `ridge` console script.
#   5. A Jupyter kernel for the venv, named $KERNEL_NAME (the kernelspec of examples/*.ipynb),
#      under the venv (--sys-prefix: .venv/share/jupyter/kernels/), so a notebook opened by the
#      venv's Jupyter (`make notebook`) runs on the interpreter that imports ridge, not on
#      Debian's /usr/bin/python3 (`No module named 'ridge'`).
#
# Network steps (apt, pip) are retried; RETRIES (default 4) sets how often.
#
# A second run finds everything in place and returns in about a second.
set -euo pipefail
cd "$(dirname "$0")/.."

VENV=${VENV:-.venv}
KERNEL_NAME=ridge   # the notebooks' kernelspec name (tests/test_examples.py checks they match)
APT_PACKAGES=(
  python3-dolfinx python3-venv python3-setuptools python3-wheel
  python3-numpy python3-scipy python3-matplotlib python3-meshio
  python3-h5py   # meshio's XDMF writer needs it; python3-meshio only recommends it
  python3-pytest python3-pytest-xdist python3-hypothesis python3-tqdm   # xdist: make test on both cores
  python3-nbclient python3-nbformat python3-ipykernel   # executes examples/*.ipynb in the tests
  python3-sphinx python3-myst-parser python3-sphinx-rtd-theme python3-nbsphinx   # make docs
  python3-sphinx-argparse libjs-mathjax pandoc   # the CLI reference, equations offline; nbsphinx needs pandoc
  python3-distributed python3-dask   # studies on --workers N / --scheduler (ridge.runner.executor)
  libopenblas0-pthread   # optimised BLAS/LAPACK behind numpy and scipy (and PETSc's dense kernels)
  xvfb xauth
  libegl-mesa0 libgbm1   # Mesa EGL+GBM: without them VTK under Xvfb made no shaders on a minimal Debian 12 (render_tip)
  libegl1   # the EGL loader (libEGL.so.1) VTK's EGL window opens: Debian 13 has only Mesa's vendor library without it, and render_tip fell back to Xvfb
  libglu1-mesa libgl1 libopengl0 libgomp1 libxcursor1 libxft2 libxinerama1 libxrender1
)
PYPI_PACKAGES=(gmsh==4.15.2 pyvista==0.49.3)

retry() {
  local n=1 max=${RETRIES:-4}
  until "$@"; do
    ((n >= max)) && { echo "bootstrap: failed $max times: $*" >&2; return 1; }
    echo "bootstrap: attempt $n failed; retrying in $((10 * n)) s: $*" >&2
    sleep $((10 * n))
    n=$((n + 1))
  done
}

missing=()
for p in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "bootstrap: installing Debian packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  retry apt-get -o Acquire::Retries=3 update -q
  retry apt-get -o Acquire::Retries=3 install -y -q --no-install-recommends "${missing[@]}"
fi

if [ ! -x "$VENV/bin/python" ]; then
  echo "bootstrap: creating $VENV (with Debian's site packages)"
  /usr/bin/python3 -m venv --system-site-packages "$VENV"
fi

# Pin every Debian-provided core package at the version Debian installed, and hold pip to what
# Debian's book stack (Sphinx, myst-parser) requires of the packages it shares with PyPI's: pyvista
# pulls cyclopts -> rich -> markdown-it-py, and unconstrained pip put markdown-it-py 4.4 into the
# venv beside Debian 12's myst-parser 0.18.1 (which requires < 3.0) with a resolver ERROR in the
# log; constrained it takes 2.2.0, which satisfies both (Debian 13's 3.0.0 already does).
constraints="$VENV/constraints.txt"
"$VENV/bin/python" - > "$constraints" <<'PY'
import importlib.metadata as md
from packaging.requirements import Requirement
for name in ("numpy", "scipy", "petsc4py", "mpi4py", "matplotlib", "meshio"):
    try:
        print(f"{name}=={md.version(name)}")
    except md.PackageNotFoundError:
        pass
for dist in ("sphinx", "myst-parser", "mdit-py-plugins", "nbsphinx"):
    try:
        requires = md.requires(dist) or []
    except md.PackageNotFoundError:
        continue
    for line in requires:
        req = Requirement(line)
        if req.marker is None and req.specifier:  # unconditional and versioned
            print(f"{req.name}{req.specifier}")
PY

need_pip=0
for p in "${PYPI_PACKAGES[@]}"; do  # installed at the pinned version (name==version)?
  "$VENV/bin/python" -c "import importlib.metadata as m, sys
n, v = sys.argv[1].split('==')
sys.exit(m.version(n) != v)" "$p" 2>/dev/null || need_pip=1
done
# ... and nothing installed outside the constraints (a venv made before they held markdown-it-py)?
"$VENV/bin/python" - "$constraints" <<'PY' || need_pip=1
import importlib.metadata as md, sys
from packaging.requirements import Requirement
for line in open(sys.argv[1]):
    req = Requirement(line)
    try:
        version = md.version(req.name)
    except md.PackageNotFoundError:
        continue
    if not req.specifier.contains(version, prereleases=True):
        sys.exit(f"bootstrap: {req.name} {version} is outside the constraint {req.specifier}")
PY
if ((need_pip)); then
  echo "bootstrap: installing from PyPI: ${PYPI_PACKAGES[*]} (constrained by $constraints)"
  retry "$VENV/bin/pip" install -q --disable-pip-version-check --retries 5 -c "$constraints" \
    "${PYPI_PACKAGES[@]}"
fi

# (again when the `ridge` script predates pyproject.toml's entry point, ridge.__main__:main)
if ! "$VENV/bin/python" -c "import ridge.fem, ridge.bem, ridge.exact, ridge.meshes" 2>/dev/null || [ ! -x "$VENV/bin/ridge" ] \
    || ! grep -q "from ridge.__main__ import main" "$VENV/bin/ridge"; then
  echo "bootstrap: installing the project (editable)"
  "$VENV/bin/pip" install -q --disable-pip-version-check --no-build-isolation --no-deps -e .
fi

kernel="$VENV/share/jupyter/kernels/$KERNEL_NAME/kernel.json"
if [ ! -f "$kernel" ] || ! grep -q "\"$(cd "$VENV/bin" && pwd)/python\"" "$kernel"; then
  echo "bootstrap: registering the Jupyter kernel '$KERNEL_NAME' for $VENV"
  PYDEVD_DISABLE_FILE_VALIDATION=1 "$VENV/bin/python" -m ipykernel install --sys-prefix --name "$KERNEL_NAME" \
    --display-name "Python (ridge .venv)" > /dev/null
fi
