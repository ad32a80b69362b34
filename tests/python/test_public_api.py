"""The public API: every module's __all__ lists what it exports, each exported class and function has
a docstring, and help()/repr name the public path (dshumanoid.ik.WholeBodyIk), never the private
core (dshumanoid._core) nor a C++ type (dshumanoid::CollisionModel); helpers a module imports (np,
Callable, the kinematics functions in dshumanoid.models) are not among its public names."""
import importlib
import inspect
import pickle
import pydoc
import re
import runpy
from pathlib import Path

import pytest

PUBLIC_MODULES = runpy.run_path(str(Path(__file__).resolve().parents[2] / "scripts" / "build_api_docs.py"))[
    "PUBLIC_MODULES"]
PRIVATE = re.compile(r"dshumanoid\._core[\w.]*|dshumanoid::\w+")


def exported(module_name):
    m = importlib.import_module(module_name)
    assert isinstance(getattr(m, "__all__", None), list), f"{module_name} has no __all__"
    return m, [(n, getattr(m, n)) for n in m.__all__]


def documented(obj) -> bool:
    doc = (inspect.getdoc(obj) or "").strip()
    return bool(doc) and not (inspect.isclass(obj) and doc.startswith(f"{obj.__name__}("))  # dataclass's own


@pytest.mark.parametrize("module_name", PUBLIC_MODULES)
def test_every_exported_class_and_function_has_a_docstring(module_name):
    m, names = exported(module_name)
    assert (m.__doc__ or "").strip(), f"{module_name} has no module docstring"
    missing = [n for n, o in names if (inspect.isclass(o) or callable(o)) and not documented(o)]
    assert not missing, f"{module_name}: no docstring for {missing}"


@pytest.mark.parametrize("module_name", PUBLIC_MODULES)
def test_help_names_public_paths_only(module_name):
    _, names = exported(module_name)
    leaks = {}
    for n, o in names:
        if inspect.ismodule(o) or not (inspect.isclass(o) or callable(o)):
            continue
        if getattr(o, "__module__", "").startswith("dshumanoid._core"):
            leaks[n] = o.__module__
        hits = set(PRIVATE.findall(pydoc.render_doc(o)))
        if hits:
            leaks[n] = sorted(hits)
    assert not leaks, f"{module_name}: private or C++ names in help(): {leaks}"


@pytest.mark.parametrize("module_name", PUBLIC_MODULES)
def test_dir_lists_the_public_names(module_name):
    m, _ = exported(module_name)
    submodules = {n for n in dir(m) if inspect.ismodule(getattr(m, n)) and getattr(m, n).__name__ == f"{module_name}.{n}"}
    public = {n for n in dir(m) if not n.startswith("_")} - submodules
    assert public <= set(m.__all__) | {"annotations"}, f"{module_name}: not in __all__: {sorted(public - set(m.__all__))}"


def test_the_reported_namespace_leaks_are_gone():
    import dshumanoid as dsh

    assert "forward_kinematics" not in dir(dsh.models) and "forward_kinematics" not in dsh.models.__all__
    assert not {"np", "Callable"} & set(dir(dsh.ds))
    assert dsh.control.GraspController.__module__ == "dshumanoid.control"
    assert repr(dsh.ik.WholeBodyIk) == "<class 'dshumanoid.ik.WholeBodyIk'>"
    assert pickle.loads(pickle.dumps(dsh.collision.CollisionModel)) is dsh.collision.CollisionModel  # by public path
