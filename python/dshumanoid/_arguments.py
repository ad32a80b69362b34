"""Clear errors for arguments the compiled functions cannot take.

When no overload of a pybind11 function accepts its arguments, pybind11 raises a TypeError that
lists the signatures and prints every argument (whole arrays included). `install()` wraps the
functions and methods of `dshumanoid._core` so that such a call raises instead a ValueError (a
wrong shape, dtype or value) or a TypeError (a wrong kind of object) naming the argument and
what it expected, without printing the input. Calls that succeed are not affected.
"""
from __future__ import annotations

import functools
import re
import types

import numpy as np

_GENERIC = ("incompatible function arguments", "incompatible constructor arguments")
_SHAPE = re.compile(r'"\[(\w+), (\w+)\]"')


def _split_top(text: str) -> list[str]:
    """Split at commas outside brackets and quotes."""
    out, depth, cur, quote = [], 0, [], None
    for ch in text:
        if quote:
            cur.append(ch)
            quote = None if ch == quote else quote
            continue
        if ch in "\"'":
            quote = ch
        elif ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        elif ch == "," and depth == 0:
            out.append("".join(cur).strip())
            cur = []
            continue
        cur.append(ch)
    if "".join(cur).strip():
        out.append("".join(cur).strip())
    return out


def _signatures(doc: str, name: str) -> list[list[tuple[str, str]]]:
    """[(parameter, annotation), ...] of each overload in a pybind11 docstring (no '*' marker)."""
    sigs = []
    for line in (doc or "").splitlines():
        line = re.sub(r"^\d+\.\s*", "", line.strip())
        if not line.startswith(name + "("):
            continue
        depth, end = 0, None
        for i, ch in enumerate(line):
            depth += ch == "("
            depth -= ch == ")"
            if depth == 0 and ch == ")":
                end = i
                break
        params = []
        for p in _split_top(line[len(name) + 1:end]):
            if p in ("*", "/") or ":" not in p:
                continue
            pname, ann = p.split(":", 1)
            params.append((pname.strip(), ann.split(" = ")[0].strip()))
        sigs.append(params)
    return sigs


def _expected_shape(ann: str):
    m = _SHAPE.search(ann)
    if not m:
        return None
    rows, cols = m.groups()
    if cols == "1":  # a vector: (n,) or any length
        return (int(rows),) if rows.isdigit() else (None,)
    return (int(rows) if rows.isdigit() else None, int(cols) if cols.isdigit() else None)


def _shape_text(shape) -> str:
    inner = ", ".join("n" if s is None else str(s) for s in shape)
    return f"({inner},)" if len(shape) == 1 else f"({inner})"


def _problem(pname: str, ann: str, value) -> Exception | None:
    """What is wrong with value for a parameter annotated ann, or None when nothing is seen."""
    optional = "| None" in ann
    if value is None:
        return None if optional else TypeError(f"argument {pname!r} must not be None")
    if "numpy" in ann:
        shape = _expected_shape(ann)
        try:
            a = np.asarray(value)
        except Exception:  # noqa: BLE001 -- any conversion failure is the user's input
            return TypeError(f"argument {pname!r} must be array-like, got {type(value).__name__}")
        if a.dtype.kind not in "biuf":
            return TypeError(f"argument {pname!r} must be a numeric array, got dtype {a.dtype}")
        if a.dtype.kind == "b":
            return TypeError(f"argument {pname!r} must be a numeric array, got booleans")
        if shape is not None:
            ok = a.ndim == len(shape) and all(e is None or e == s for e, s in zip(shape, a.shape))
            if not ok:
                return ValueError(f"argument {pname!r} must have shape {_shape_text(shape)}, got shape {a.shape}")
        return None
    if "SupportsInt" in ann or ann == "int":
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
            return TypeError(f"argument {pname!r} must be an integer, got {value!r} ({type(value).__name__})")
        return None
    if "SupportsFloat" in ann or ann == "float":
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
            return TypeError(f"argument {pname!r} must be a number, got {type(value).__name__}")
        if isinstance(value, np.ndarray):
            return TypeError(f"argument {pname!r} must be a number, got an array of shape {value.shape}")
        return None
    if ann == "bool":
        if not isinstance(value, (bool, np.bool_)):
            return TypeError(f"argument {pname!r} must be True or False, got {type(value).__name__}")
        return None
    if ann == "str":
        return None if isinstance(value, str) else TypeError(f"argument {pname!r} must be a string, got {type(value).__name__}")
    if ann.startswith("dshumanoid.") and ann.split(".")[-1][:1].isupper():  # a bound class, by its public path
        cls = ann.split(".")[-1]
        if type(value).__name__ != cls:
            return TypeError(f"argument {pname!r} must be {'an' if cls[0] in 'AEIOU' else 'a'} {cls}, got {type(value).__name__}")
    return None


def _explain(name: str, doc: str, args, kwargs) -> Exception:
    findings = []
    for params in _signatures(doc, name):
        names = [p for p, _ in params]
        if len(args) > len(params) or any(k not in names for k in kwargs):
            unknown = [k for k in kwargs if k not in names]
            findings.append(TypeError(f"unknown keyword argument(s) {', '.join(map(repr, unknown))}; "
                                      f"parameters: {', '.join(names)}") if unknown else
                            TypeError(f"takes at most {len(params)} arguments, got {len(args)}"))
            continue
        bound = dict(zip(names, args), **kwargs)
        for pname, ann in params:
            if pname in bound:
                p = _problem(pname, ann, bound[pname])
                if p is not None:
                    findings.append(p)
                    break
    if findings:
        e = findings[0]
        return type(e)(f"{name}(): {e}")
    sigs = "; ".join("(" + ", ".join(p for p, _ in s) + ")" for s in _signatures(doc, name))
    return TypeError(f"{name}(): the arguments match none of its signatures {sigs}")


def _wrap(f, name: str, qualname: str | None = None):
    @functools.wraps(f)
    def call(*args, **kwargs):
        try:
            return f(*args, **kwargs)
        except TypeError as e:
            if not any(g in str(e) for g in _GENERIC):
                raise
            raise _explain(name, f.__doc__, args, kwargs) from None
    call.__qualname__ = qualname or name  # pybind11's own is its internal function-record type's
    return call


def _is_pybind_builtin(v) -> bool:
    return isinstance(v, types.BuiltinFunctionType) and "(" in (v.__doc__ or "")


def install(core) -> None:
    """Wrap every function and method of the compiled module's submodules (once)."""
    for mod in [core] + [getattr(core, n) for n in dir(core) if isinstance(getattr(core, n), types.ModuleType)]:
        for attr in list(vars(mod)):
            v = getattr(mod, attr)
            if _is_pybind_builtin(v):
                setattr(mod, attr, _wrap(v, attr))
            elif isinstance(v, type) and v.__module__.startswith("dshumanoid"):  # bound here, public module
                for m_name, m in list(vars(v).items()):
                    if m_name.startswith("__") and m_name != "__init__":
                        continue
                    if type(m).__name__ == "instancemethod":
                        setattr(v, m_name, _wrap(m.__func__, m_name, f"{v.__name__}.{m_name}"))
                    elif isinstance(m, staticmethod) and _is_pybind_builtin(m.__func__):
                        setattr(v, m_name, staticmethod(_wrap(m.__func__, m_name, f"{v.__name__}.{m_name}")))
