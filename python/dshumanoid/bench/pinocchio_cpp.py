"""Time Pinocchio's C++ library (from the ``pin`` wheel) on forward kinematics.

The harness ``pinocchio_kinematics.cpp`` (next to this file) is compiled once
with the system ``g++`` against the headers and shared libraries shipped in the
wheel's cmeel prefix, cached under ``~/.cache/dshumanoid/``, and run on the
given configurations.  See :func:`time_pinocchio_cpp`.

This module deliberately imports nothing from ``dshumanoid`` so that it can be
loaded by file path without the compiled ``_core`` extension.

ABI note: the wheel's libraries are built for the baseline ISA (x86-64/SSE2 or
aarch64/NEON), i.e. with Eigen's 16-byte alignment.  Compiling the harness with
``-march=native`` on an AVX/AVX-512 machine silently changes Eigen's alignment
(``sizeof(pinocchio::Data)`` changes, and heap blocks allocated by the library
get freed by Eigen's hand-made aligned allocator -> crash).  We therefore pin
``EIGEN_MAX_ALIGN_BYTES=16`` and ``EIGEN_MALLOC_ALREADY_ALIGNED=1`` so that the
harness uses the same Eigen ABI as the library.  The timed algorithms
(``forwardKinematics``, ``computeJointJacobians``, ``getFrameJacobian``,
``jacobianCenterOfMass``) are explicitly instantiated in
``libpinocchio_default.so`` and therefore run the wheel's own machine code;
``-march=native`` only affects the harness glue.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

__all__ = ["time_pinocchio_cpp", "find_pinocchio_prefix"]

_SOURCE = Path(__file__).resolve().parent / "pinocchio_kinematics.cpp"
_CACHE_DIR = Path.home() / ".cache" / "dshumanoid"
_OPT_FLAGS = ["-std=c++17", "-O3", "-march=native", "-DNDEBUG"]
# Keep the Eigen ABI identical to the baseline-ISA build of the wheel (see module docstring).
_ABI_FLAGS = ["-DEIGEN_MAX_ALIGN_BYTES=16", "-DEIGEN_MALLOC_ALREADY_ALIGNED=1"]
# Compile definitions that Pinocchio's exported CMake targets (pinocchio_headers,
# pinocchio_default, pinocchio_parsers) give to their consumers.  The Boost.MPL limits
# size the joint boost::variant and must match the library.
_PINOCCHIO_DEFS = [
    "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION",
    "-DPINOCCHIO_WITH_URDFDOM",
    "-DBOOST_MPL_LIMIT_LIST_SIZE=30",
    "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
    "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
    "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
]
_LIBS = ["pinocchio_parsers", "pinocchio_default"]
_COMPILE_TIMEOUT_S = 600.0
_DEFAULT_RUN_TIMEOUT_S = 600.0


class _Unavailable(Exception):
    """Internal: carries the one-line reason returned as ``{"unavailable": reason}``."""


def _one_line(text: str, limit: int = 600) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _is_prefix(p: Path) -> bool:
    return (p / "include" / "pinocchio" / "config.hpp").is_file() and any(
        (p / lib / "libpinocchio_default.so").exists() for lib in ("lib", "lib64")
    )


def find_pinocchio_prefix() -> Path | None:
    """Install prefix holding ``include/pinocchio`` and ``lib/libpinocchio_default.so``.

    1. Walk up from the ``pinocchio`` Python package location (found with
       ``importlib.util.find_spec``, which does not import it).  For the ``pin`` wheel
       the package lives in ``<site-packages>/cmeel.prefix/lib/pythonX.Y/site-packages``,
       so this lands on the cmeel prefix; it also works for conda / system installs
       (``<prefix>/lib/pythonX.Y/site-packages/pinocchio``).
    2. ``<entry>/cmeel.prefix`` for every ``sys.path`` entry (what ``cmeel.pth`` does),
       in case the Python package is not importable.
    """
    candidates: list[Path] = []
    try:
        spec = importlib.util.find_spec("pinocchio")
    except (ImportError, ValueError):
        spec = None
    if spec is not None:
        locs = list(spec.submodule_search_locations or [])
        if spec.origin and spec.origin not in ("built-in", "frozen"):
            locs.append(str(Path(spec.origin).parent))
        for loc in locs:
            candidates.extend(Path(loc).resolve().parents)
    for entry in sys.path:
        if entry:
            candidates.append(Path(entry) / "cmeel.prefix")
    seen: set[Path] = set()
    for c in candidates:
        if c in seen:
            continue
        seen.add(c)
        if _is_prefix(c):
            return c
    return None


def _pinocchio_version(prefix: Path) -> str:
    text = (prefix / "include" / "pinocchio" / "config.hpp").read_text(errors="replace")
    m = re.search(r'#\s*define\s+PINOCCHIO_VERSION\s+"([^"]+)"', text)
    return m.group(1) if m else "unknown"


def _eigen_version(include_dir: Path) -> str | None:
    macros = include_dir / "Eigen" / "src" / "Core" / "util" / "Macros.h"
    try:
        text = macros.read_text(errors="replace")
    except OSError:
        return None
    parts = [
        re.search(rf"#define\s+EIGEN_{k}_VERSION\s+(\d+)", text) for k in ("WORLD", "MAJOR", "MINOR")
    ]
    return ".".join(p.group(1) for p in parts) if all(parts) else "unknown"


def _find_eigen(prefix: Path) -> tuple[Path, str]:
    """Eigen include dir: the prefix's own (cmeel-eigen) first, then the system one."""
    cands = [prefix / "include" / "eigen3", prefix / "include"]
    if os.environ.get("EIGEN3_INCLUDE_DIR"):
        cands.append(Path(os.environ["EIGEN3_INCLUDE_DIR"]))
    cands += [Path("/usr/include/eigen3"), Path("/usr/local/include/eigen3")]
    for c in cands:
        if (c / "Eigen" / "Core").is_file():
            version = _eigen_version(c) or "unknown"
            if version != "unknown" and tuple(int(x) for x in version.split(".")) < (3, 4, 0):
                continue  # Pinocchio 3/4 headers need Eigen >= 3.4
            return c, version
    raise _Unavailable(
        "Eigen >= 3.4 headers not found (not in the pin wheel's cmeel prefix; "
        "install libeigen3-dev or cmeel-eigen)"
    )


def _find_urdf_model(prefix: Path) -> list[str]:
    """``pinocchio/parsers/urdf.hpp`` includes <urdf_model/model.h> (urdfdom_headers).

    The pin wheel does not ship it (cmeel-urdfdom-headers is a build-only dependency).
    Only forward declarations are used by the file-based ``buildModel``, so the system
    copy (Debian liburdfdom-headers-dev) is fine.  Returns the extra -I flags needed.
    """
    for c in (prefix / "include", prefix / "include" / "urdfdom_headers"):
        if (c / "urdf_model" / "model.h").is_file():
            return [] if c == prefix / "include" else [f"-I{c}"]
    for c in (Path("/usr/include"), Path("/usr/local/include")):
        if (c / "urdf_model" / "model.h").is_file():
            return []  # default system include dirs, searched after -I
    raise _Unavailable(
        "urdfdom headers (urdf_model/model.h) not found; install liburdfdom-headers-dev "
        "or cmeel-urdfdom-headers"
    )


def _libdir(prefix: Path) -> Path:
    for lib in ("lib", "lib64"):
        d = prefix / lib
        if all((d / f"lib{name}.so").exists() for name in _LIBS):
            return d
    raise _Unavailable(f"libpinocchio_parsers.so / libpinocchio_default.so not found under {prefix}")


def _compiler_id(cxx: str) -> str:
    try:
        out = subprocess.run([cxx, "--version"], capture_output=True, text=True, timeout=30)
        return out.stdout.splitlines()[0] if out.stdout else cxx
    except (OSError, subprocess.SubprocessError):
        return cxx


def _compile_error_summary(stderr: str, n: int = 4) -> str:
    lines = [ln.strip() for ln in stderr.splitlines() if ln.strip()]
    errors = [ln for ln in lines if "error" in ln.lower()]
    return " | ".join((errors or lines)[:n]) or "no compiler output"


def _build(cxx: str, prefix: Path) -> tuple[Path, bool, float | None, dict]:
    """Return (binary, compiled_now, compile_seconds, build_info); compiles at most once per key."""
    if not _SOURCE.is_file():
        raise _Unavailable(f"harness source missing: {_SOURCE}")
    eigen_dir, eigen_version = _find_eigen(prefix)
    urdf_flags = _find_urdf_model(prefix)
    libdir = _libdir(prefix)
    version = _pinocchio_version(prefix)

    flags = (
        _OPT_FLAGS
        + _ABI_FLAGS
        + _PINOCCHIO_DEFS
        + [f"-I{prefix / 'include'}", f"-I{eigen_dir}"]
        + urdf_flags
    )
    link = [f"-L{libdir}", *[f"-l{name}" for name in _LIBS], f"-Wl,-rpath,{libdir}"]

    h = hashlib.sha256()
    h.update(_SOURCE.read_bytes())
    for part in (version, eigen_version, _compiler_id(cxx), *flags, *link):
        h.update(b"\0" + part.encode())
    key = h.hexdigest()[:16]

    _CACHE_DIR.mkdir(parents=True, exist_ok=True)
    binary = _CACHE_DIR / f"pinocchio_kinematics-{version}-{key}"
    info = {
        "binary": str(binary),
        "cache_key": key,
        "prefix": str(prefix),
        "eigen_include": str(eigen_dir),
        "cxxflags": " ".join(flags),
    }
    failed_marker = binary.with_name(binary.name + ".failed")
    if os.access(binary, os.X_OK):
        return binary, False, None, info
    if failed_marker.is_file():  # a deterministic compile failure is not retried for this key
        raise _Unavailable(failed_marker.read_text(errors="replace").strip() + " (cached)")

    # Serialise concurrent builds of the same key; re-check once we hold the lock.
    lock_path = _CACHE_DIR / f".{binary.name}.lock"
    with open(lock_path, "w") as lock:
        try:
            import fcntl

            fcntl.flock(lock, fcntl.LOCK_EX)
        except (ImportError, OSError):
            pass
        if os.access(binary, os.X_OK):
            return binary, False, None, info
        if failed_marker.is_file():
            raise _Unavailable(failed_marker.read_text(errors="replace").strip() + " (cached)")
        tmp = binary.with_name(f".{binary.name}.{os.getpid()}.tmp")
        cmd = [cxx, *flags, str(_SOURCE), "-o", str(tmp), *link]
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=_COMPILE_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            tmp.unlink(missing_ok=True)
            raise _Unavailable(f"compiling {_SOURCE.name} timed out after {_COMPILE_TIMEOUT_S:.0f} s")
        except OSError as e:
            raise _Unavailable(f"cannot run {cxx}: {e}")
        dt = time.perf_counter() - t0
        if proc.returncode != 0 or not tmp.is_file():
            tmp.unlink(missing_ok=True)
            reason = _one_line(
                f"compile failed (rc={proc.returncode}): {_compile_error_summary(proc.stderr)}"
            )
            try:
                failed_marker.write_text(reason + "\n")
            except OSError:
                pass
            raise _Unavailable(reason)
        os.replace(tmp, binary)
    return binary, True, dt, info


def _validate(urdf: str, Q: np.ndarray, frames: list[str], checksum: float) -> bool | None:
    """Recompute the harness checksum with Pinocchio's Python bindings (same library).

    Guards against a silent Eigen/Pinocchio ABI mismatch between the harness and the
    wheel's shared libraries.  Returns None if the bindings are unavailable.
    """
    try:
        import pinocchio as pin
    except Exception:
        return None
    model = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())
    data = model.createData()
    fids = [model.getFrameId(f) for f in frames]
    last = model.njoints - 1
    s = 0.0
    for q in Q:
        pin.forwardKinematics(model, data, q)
        s += float(data.oMi[last].translation.sum())
        pin.computeJointJacobians(model, data, q)
        for fid in fids:
            s += float(pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED).sum())
        s += float(np.asarray(pin.jacobianCenterOfMass(model, data, False)).sum())
    return bool(abs(s - checksum) <= 1e-8 * max(1.0, abs(s)))


def time_pinocchio_cpp(
    urdf: str,
    Q_pin: np.ndarray,
    frames: list[str],
    repeats: int,
    *,
    validate: bool = True,
    timeout: float | None = None,
) -> dict:
    """Time Pinocchio's C++ library on forward kinematics of ``urdf`` (free-flyer root).

    Args:
        urdf: path of the URDF file.
        Q_pin: (n, nq) configurations in Pinocchio's layout
            (base xyz, quaternion x y z w, joints).
        frames: frame names whose LOCAL_WORLD_ALIGNED Jacobians are computed in (b).
        repeats: number of back-to-back calls averaged per configuration.
        validate: recompute the harness checksum with the Python bindings and fail
            (``unavailable``) on mismatch; skipped if ``pinocchio`` is not importable.
        timeout: seconds allowed for the benchmark run (default 600).

    Returns:
        The harness JSON: ``pinocchio_version``, ``fk_us`` (per-configuration mean of
        ``forwardKinematics``, microseconds), ``fk_jac_us`` (``computeJointJacobians`` +
        ``getFrameJacobian`` per frame + ``jacobianCenterOfMass(model, data, false)``),
        ``checksum`` and a few informative extras (``nq``, ``nv``, ``eigen_version``,
        ``binary``, ``compiled``, ``compile_s``, ``validated``...).  On any failure
        ``{"unavailable": "<one-line reason>"}``; this function does not raise.
    """
    try:
        cxx = shutil.which("g++")
        if cxx is None:
            raise _Unavailable("g++ not found on PATH")
        if not Path(urdf).is_file():
            raise _Unavailable(f"URDF not found: {urdf}")
        frames = [str(f) for f in frames]
        if not frames:
            raise _Unavailable("no frames given")
        if any(not f or any(c.isspace() for c in f) for f in frames):
            raise _Unavailable(f"invalid frame name in {frames!r}")
        repeats = int(repeats)
        if repeats < 1:
            raise _Unavailable(f"repeats must be >= 1, got {repeats}")
        Q = np.asarray(Q_pin, dtype=np.float64)
        if Q.ndim == 1:
            Q = Q[None, :]
        if Q.ndim != 2 or Q.shape[0] == 0 or Q.shape[1] < 7:
            raise _Unavailable(f"Q_pin must be (n, nq) with nq >= 7, got shape {Q.shape}")
        if not np.isfinite(Q).all():
            raise _Unavailable("Q_pin contains non-finite values")

        prefix = find_pinocchio_prefix()
        if prefix is None:
            raise _Unavailable("Pinocchio C++ headers/libraries not found (is the 'pin' wheel installed?)")
        binary, compiled, compile_s, info = _build(cxx, prefix)

        with tempfile.TemporaryDirectory(prefix="dshumanoid-pin-") as tmp:
            cfg = Path(tmp) / "configs.txt"
            np.savetxt(cfg, Q, fmt="%.17g")
            cmd = [str(binary), str(urdf), str(cfg), str(repeats), *frames]
            try:
                proc = subprocess.run(
                    cmd,
                    capture_output=True,
                    text=True,
                    timeout=_DEFAULT_RUN_TIMEOUT_S if timeout is None else timeout,
                )
            except subprocess.TimeoutExpired:
                raise _Unavailable("benchmark run timed out")
            except OSError as e:
                raise _Unavailable(f"cannot run {binary.name}: {e}")
        if proc.returncode != 0:
            msg = proc.stderr.strip().splitlines()
            detail = msg[-1] if msg else "no stderr"
            if proc.returncode < 0:
                detail = f"killed by signal {-proc.returncode}; {detail}"
            raise _Unavailable(f"benchmark run failed (rc={proc.returncode}): {detail}")
        try:
            result = json.loads(proc.stdout)
        except json.JSONDecodeError as e:
            raise _Unavailable(f"cannot parse harness output: {e}: {proc.stdout[:200]!r}")
        if len(result.get("fk_us", ())) != Q.shape[0] or len(result.get("fk_jac_us", ())) != Q.shape[0]:
            raise _Unavailable("harness returned a wrong number of timings")

        validated = None
        if validate:
            try:
                validated = _validate(str(urdf), Q, frames, float(result["checksum"]))
            except Exception as e:  # validation itself broke: report, don't hide timings
                validated = None
                result["validation_error"] = _one_line(f"{type(e).__name__}: {e}")
            if validated is False:
                raise _Unavailable(
                    "harness results disagree with Pinocchio's Python bindings "
                    "(Eigen/Pinocchio ABI mismatch?)"
                )
        result.update(info)
        result.update(compiled=compiled, compile_s=compile_s, validated=validated)
        return result
    except _Unavailable as e:
        return {"unavailable": _one_line(str(e))}
    except Exception as e:  # never raise to the caller
        return {"unavailable": _one_line(f"{type(e).__name__}: {e}")}
