"""Every notebook in notebooks/ runs top to bottom without error."""
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat", reason="nbformat is a test dependency: install .[test]")
nbclient = pytest.importorskip("nbclient", reason="nbclient is a test dependency: install .[test]")

NOTEBOOKS = sorted((Path(__file__).resolve().parents[3] / "notebooks").glob("*.ipynb"))


def test_there_are_notebooks():
    assert NOTEBOOKS, "no notebook found in notebooks/"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_executes(path, tmp_path, optional_shared_data, monkeypatch):
    nb = nbformat.read(path, as_version=4)
    if optional_shared_data is None:  # a bare clone: the notebooks fall back to the shipped/pip data
        monkeypatch.delenv("DSH_SHARED_DATA", raising=False)
    else:
        monkeypatch.setenv("DSH_SHARED_DATA", str(optional_shared_data))  # the kernel inherits it
    monkeypatch.delenv("MPLBACKEND", raising=False)  # the kernel's inline backend shows the figures
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors
    assert any(o.get("output_type") == "display_data" for c in nb.cells for o in c.get("outputs", [])), "no figure shown"
