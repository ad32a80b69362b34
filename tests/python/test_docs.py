"""The Python code blocks of README.md and docs/usage.md run as written: each file's blocks in order
in one namespace (later blocks use earlier names), in a temporary working folder. The bash block at
the top of the README is the set-up/demo/test entry point that CI itself runs, so it is not run here."""
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = [ROOT / "README.md", ROOT / "docs" / "usage.md"]
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)


def python_blocks(path: Path) -> list[tuple[int, str]]:
    """(line number, code) of every ```python block of a Markdown file."""
    text = path.read_text()
    return [(text[:m.start()].count("\n") + 1, m.group(2)) for m in FENCE.finditer(text) if m.group(1) == "python"]


def test_the_documents_have_python_blocks():
    for path in DOCS:
        assert python_blocks(path), f"no python block found in {path}: did the fence syntax change?"


@pytest.mark.parametrize("path", DOCS, ids=[p.name for p in DOCS])
def test_code_blocks_run_as_written(path, tmp_path, monkeypatch):
    pytest.importorskip("matplotlib", reason="the usage snippets plot: matplotlib is a dependency")
    monkeypatch.chdir(tmp_path)  # snippets that write files write them here
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace: dict = {"__name__": "__docs__"}
    for line, code in python_blocks(path):
        try:
            exec(compile(code, f"{path.name}:{line}", "exec"), namespace)
        except Exception as error:
            raise AssertionError(f"{path.relative_to(ROOT)} line {line}: the block fails: "
                                 f"{type(error).__name__}: {error}") from error
