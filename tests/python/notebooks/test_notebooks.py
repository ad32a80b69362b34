"""Every notebook in notebooks/ runs top to bottom without error, and every figure it draws follows
the plot conventions (tests/python/figure_checks.py); the committed notebooks carry their outputs
(a reader on the repository page sees the figures) without local paths or timing metadata."""
import json
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat", reason="nbformat is a test dependency: install .[test]")
nbclient = pytest.importorskip("nbclient", reason="nbclient is a test dependency: install .[test]")

ROOT = Path(__file__).resolve().parents[3]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
CHECKS = Path(__file__).resolve().parents[1]  # tests/python, where figure_checks.py is

# Run first in the kernel: every figure is checked when the inline backend closes it after its cell.
CHECK_FIGURES = f"""
import sys as _sys
_sys.path.insert(0, {str(CHECKS)!r})
import matplotlib.pyplot as _plt
from matplotlib._pylab_helpers import Gcf as _Gcf
from figure_checks import figure_problems as _figure_problems
_figures_checked, _figure_report = [], []
_close = _plt.close
def _checked_close(fig=None):
    for _m in _Gcf.get_all_fig_managers():
        _f = _m.canvas.figure
        if (fig in (None, "all") or fig is _f) and all(_f is not _g for _g in _figures_checked):
            _figures_checked.append(_f)
            _figure_report.append([_f.axes[0].get_title() if _f.axes else "", _figure_problems(_f)])
    return _close(fig) if fig is not None else _close()
_plt.close = _checked_close
"""
REPORT_FIGURES = "import json as _json; print(_json.dumps(_figure_report))"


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
    n_cells = len(nb.cells)
    nb.cells = [nbformat.v4.new_code_cell(CHECK_FIGURES)] + nb.cells + [nbformat.v4.new_code_cell(REPORT_FIGURES)]
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors
    own = nb.cells[1:1 + n_cells]
    shown = sum(o.get("output_type") == "display_data" for c in own for o in c.get("outputs", []))
    assert shown, "no figure shown"
    report = json.loads("".join(o["text"] for o in nb.cells[-1].outputs if o.get("output_type") == "stream"))
    assert len(report) == shown, report  # each shown figure was checked once
    problems = [(title, p) for title, found in report for p in found]
    assert not problems, problems


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_committed_notebook_has_its_outputs(path):
    nb = nbformat.read(path, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(c.outputs for c in code), "execute it and save it: python scripts/execute_notebooks.py"
    assert [c.execution_count for c in code] == list(range(1, len(code) + 1))  # top to bottom in one run
    outputs = [o for c in code for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    assert sum("image/png" in o.get("data", {}) for o in outputs) >= 1
    assert not [c.id for c in code if "execution" in c.metadata], "timing metadata: save without record_timing"
    text = path.read_text()
    for local in ("/home/", "/work/", "/tmp/", "site-packages"):
        assert local not in text, f"a local path ({local}) in the committed outputs"
    assert path.stat().st_size < 600_000, "figures too large: lower the dpi or the streamline density"
