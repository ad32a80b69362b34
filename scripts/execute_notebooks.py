"""Execute the notebooks in place, as a reader's clone runs them, so that the repository page shows
their outputs: in notebooks/, with DSH_SHARED_DATA unset (the package's own data), without the
volatile metadata (execution timings, the Python patch version).

Usage: python scripts/execute_notebooks.py [NOTEBOOK ...]   (default: notebooks/*.ipynb)
The package must be importable by the kernel (installed, or PYTHONPATH=<repo>/python).
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import nbclient
import nbformat

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"


def execute(path: Path) -> None:
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3", record_timing=False,
                                     resources={"metadata": {"path": str(path.parent)}})
    client.execute()
    nb.metadata.get("language_info", {}).pop("version", None)
    nbformat.write(nb, path)
    size = path.stat().st_size
    print(f"{path.name}: {len(nb.cells)} cells, {size / 1024:.0f} KiB")


def main(argv: list[str]) -> int:
    os.environ.pop("DSH_SHARED_DATA", None)  # the kernel inherits the environment: no shared data
    os.environ.pop("MPLBACKEND", None)  # the kernel's inline backend draws the figures
    for path in [Path(a) for a in argv] or sorted(NOTEBOOKS.glob("*.ipynb")):
        execute(path.resolve())
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
