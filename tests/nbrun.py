"""Execute a notebook with nbclient on this interpreter (the venv that has ridge installed)."""

import json
import os
import sys
from pathlib import Path


def execute(path: Path, workdir: Path, timeout: int = 600):
    """Run every cell of ``path`` in a kernel started by ``sys.executable``; return the notebook.
    The kernel spec goes to a private JUPYTER_PATH, so Debian's /usr/bin/python3 kernel (no
    ridge) is never picked."""
    import nbformat
    from nbclient import NotebookClient

    spec = workdir / "jupyter" / "kernels" / "ridge-venv"
    spec.mkdir(parents=True, exist_ok=True)
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-Xfrozen_modules=off", "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "ridge venv", "language": "python"}))
    os.environ["JUPYTER_PATH"] = str(workdir / "jupyter")
    os.environ["PYDEVD_DISABLE_FILE_VALIDATION"] = "1"
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=timeout, kernel_name="ridge-venv",
                   resources={"metadata": {"path": str(workdir)}}).execute()
    return nb
