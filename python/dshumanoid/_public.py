"""Re-export of the C++ core's names under the public modules (dshumanoid.ik, ...), so that help(),
repr() and pickle name the public path (dshumanoid.ik.WholeBodyIk) instead of dshumanoid._core."""
from __future__ import annotations

import sys
from types import ModuleType


def reexport(core: ModuleType, public_name: str, names: list[str] | None = None) -> list[str]:
    """Put the public names of `core` into the module `public_name` with __module__ set to it; returns them."""
    names = sorted(n for n in dir(core) if not n.startswith("_")) if names is None else names
    target = sys.modules[public_name].__dict__
    for name in names:
        obj = getattr(core, name)
        if getattr(obj, "__module__", "").startswith("dshumanoid._core"):
            try:
                obj.__module__ = public_name
            except (AttributeError, TypeError):  # a type that refuses it keeps the core's path
                pass
        target[name] = obj
    return names


def public_dir(names: list[str]):
    """A module __dir__ (PEP 562) listing only the public names (helpers such as np stay private)."""
    return lambda: sorted(names)
