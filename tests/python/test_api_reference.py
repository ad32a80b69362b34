"""The API reference (scripts/build_api_docs.py, pdoc) builds, and every public name of every public
module has its section with text from its docstring (a name without one fails here)."""
import importlib
import inspect
import re
import runpy
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    pytest.importorskip("pdoc", reason="pdoc builds the API reference: install '.[test]'")
    script = runpy.run_path(str(ROOT / "scripts" / "build_api_docs.py"))
    out = tmp_path_factory.mktemp("api")
    script["build"](out)
    return out, script["PUBLIC_MODULES"]


def test_every_public_module_has_a_page(reference):
    out, modules = reference
    for name in modules:
        page = out / (name.replace(".", "/") + ".html")
        assert page.is_file(), f"no page for {name}"


def test_every_public_name_has_a_documented_section(reference):
    out, modules = reference
    undocumented = []
    for name in modules:
        module = importlib.import_module(name)
        text = (out / (name.replace(".", "/") + ".html")).read_text()
        for public in module.__all__:
            obj = getattr(module, public)
            if inspect.ismodule(obj):
                continue
            section = re.search(rf'<section id="{re.escape(public)}">(.*?)</section>', text, re.S)
            if section is None:
                undocumented.append(f"{name}.{public}: no section")
                continue
            doc = inspect.getdoc(obj) if (inspect.isclass(obj) or callable(obj)) else None
            if doc is not None:
                words = re.findall(r"[A-Za-z]{3,}", doc)[:3]  # as typeset: quotes and markup may change
                if not words or not all(w in section.group(1) for w in words):
                    undocumented.append(f"{name}.{public}: docstring missing from its section")
    assert not undocumented, undocumented
