"""Recorded demonstrations from CSV and NPZ files, for ``dshumanoid learn`` and fit_lpvds.

A file holds one demonstration, or several told apart by a ``demo`` column that labels each row
(the rows of one label, in file order, are one demonstration; labels in order of first appearance).
Columns: ``x``, ``y`` [L] (the unit of the demonstrations, [m] for a walking robot's base) and
optionally ``heading`` [rad], so M = 2 (x, y) or 3 (x, y, heading); other columns are ignored.

- CSV: a header line naming the columns, then one sample per line (blank lines skipped).
- NPZ (numpy.savez): 1-D arrays named x, y[, heading][, demo] of one length (demo: integers,
  whole-number floats or strings); other arrays are ignored.

Each heading is unwrapped along its demo (a recorded angle wraps at +-pi: a 2 pi step would
otherwise read as a jump) and each demo is then moved by a whole number of turns so that it ends
within pi of the first demo's end (one attractor heading). Errors are ValueError naming the file,
the column, the CSV line or NPZ row and the value (FileNotFoundError for a missing file).
"""
from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from .._public import public_dir as _public_dir

__all__ = ["Demonstrations", "MIN_SAMPLES", "load_demonstrations"]
__dir__ = _public_dir(__all__)

# fewer samples than this give velocities made mostly of the one-sided end differences (smoothing
# and trimming work on 15- and 25-sample windows)
MIN_SAMPLES = 10
COORDINATES = ("x", "y", "heading")
EXTENSIONS = (".csv", ".npz")
_EXPECTED = "expected columns x, y[, heading][, demo]"


@dataclass
class Demonstrations:
    """Demonstrations read by load_demonstrations.

    Fields: positions (one (N_i, M) array per demonstration [L], heading [rad] as third column),
    names (each demo's origin for messages: "walk.csv", or "walks.csv demo 'b'"), columns (the
    coordinates, ("x", "y") or ("x", "y", "heading")), files (the paths read, in order).
    """

    positions: list[np.ndarray]
    names: list[str]
    columns: tuple[str, ...]
    files: list[str]

    @property
    def M(self) -> int:
        """Coordinates per sample (2 or 3)."""
        return len(self.columns)

    @property
    def samples(self) -> int:
        """Samples of all demonstrations together."""
        return int(sum(len(p) for p in self.positions))


def load_demonstrations(paths: Sequence[str | os.PathLike], *, min_samples: int = MIN_SAMPLES) -> Demonstrations:
    """Read demonstrations from CSV / NPZ files (module docstring for the formats).

    paths: one or more files; each gives one demo, or one per label of its ``demo`` column.
    min_samples: fewest samples a demo may have (default MIN_SAMPLES).
    Every file must have a heading column, or none. Returns Demonstrations.
    """
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    paths = [os.fspath(p) for p in paths]
    if not paths:
        raise ValueError("no demonstration files given")
    positions, names, with_heading = [], [], []
    for path in paths:
        if not os.path.exists(path):
            raise FileNotFoundError(f"{path}: no such file")
        if os.path.isdir(path):
            raise ValueError(f"{path}: is a folder, expected a .csv or .npz file")
        ext = Path(path).suffix.lower()
        if ext not in EXTENSIONS:
            raise ValueError(f"{path}: unknown extension {Path(path).suffix or '(none)'!r}, expected .csv or .npz")
        columns, demos = _read_csv(path) if ext == ".csv" else _read_npz(path)
        with_heading.append("heading" in columns)
        if with_heading[-1] != with_heading[0]:
            has, lacks = (path, paths[0]) if with_heading[-1] else (paths[0], path)
            raise ValueError(f"{has} has a heading column and {lacks} has none: give it in every file or in none")
        for label, where, data in demos:
            name = path if label is None else f"{path} demo {label!r}"
            if len(data) < min_samples:
                raise ValueError(f"{name}{where}: {len(data)} sample(s), at least {min_samples} needed")
            if with_heading[-1]:
                data[:, 2] = np.unwrap(data[:, 2])
            positions.append(data)
            names.append(name)
    if with_heading[0]:
        end = positions[0][-1, 2]
        for p in positions[1:]:
            p[:, 2] -= 2 * np.pi * np.round((p[-1, 2] - end) / (2 * np.pi))
    return Demonstrations(positions, names, COORDINATES[:3 if with_heading[0] else 2], paths)


def _split(labels: list, rows: np.ndarray, where) -> list[tuple]:
    """[(label, where-text, rows of that label)] in order of first appearance; one (None, "", rows)
    without labels."""
    if labels is None:
        return [(None, "", rows)]
    order, members = [], {}
    for n, label in enumerate(labels):
        if label not in members:
            order.append(label)
            members[label] = []
        members[label].append(n)
    return [(label, where(members[label]), rows[members[label]]) for label in order]


def _read_csv(path: str) -> tuple[list[str], list[tuple]]:
    """(header, [(label, where, (N, M) rows)]) of a CSV file with a header line."""
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            lines = list(csv.reader(f))
    except UnicodeDecodeError as e:
        raise ValueError(f"{path}: not a text file ({e.reason} at byte {e.start})") from None
    except csv.Error as e:
        raise ValueError(f"{path}: not a readable CSV file ({e})") from None
    if not lines or not any(cell.strip() for cell in lines[0]):
        raise ValueError(f"{path}: empty first line, expected a header line ({_EXPECTED})")
    header = [cell.strip() for cell in lines[0]]
    if all(_is_number(cell) for cell in header):
        raise ValueError(f"{path}: line 1 is {','.join(header)!r}, numbers, not a header line ({_EXPECTED})")
    for name in set(header):
        if header.count(name) > 1 and name in COORDINATES + ("demo",):
            raise ValueError(f"{path}: column {name!r} appears {header.count(name)} times in the header")
    for name in ("x", "y"):
        if name not in header:
            raise ValueError(f"{path}: no column {name!r} in the header ({', '.join(header)}); {_EXPECTED}")
    used = [c for c in COORDINATES if c in header]
    index = [header.index(c) for c in used]
    label_index = header.index("demo") if "demo" in header else None
    rows, labels, line_numbers = [], [], []
    for n, cells in enumerate(lines[1:], start=2):
        if not any(cell.strip() for cell in cells):
            continue
        if len(cells) != len(header):
            raise ValueError(f"{path} line {n}: {len(cells)} field(s), the header has {len(header)}")
        row = []
        for c, i in zip(used, index):
            text = cells[i].strip()
            try:
                value = float(text)
            except ValueError:
                raise ValueError(f"{path} line {n}: column {c!r} is {text!r}, not a number") from None
            if not np.isfinite(value):
                raise ValueError(f"{path} line {n}: column {c!r} is {text!r}, expected a finite number")
            row.append(value)
        if label_index is not None:
            label = cells[label_index].strip()
            if not label:
                raise ValueError(f"{path} line {n}: column 'demo' is empty, expected a label")
            labels.append(label)
        rows.append(row)
        line_numbers.append(n)
    if not rows:
        raise ValueError(f"{path}: no samples after the header line")
    lines_of = lambda members: f" (lines {line_numbers[members[0]]}-{line_numbers[members[-1]]})"  # noqa: E731
    return header, _split(labels if label_index is not None else None, np.array(rows, dtype=float), lines_of)


def _read_npz(path: str) -> tuple[list[str], list[tuple]]:
    """(array names, [(label, where, (N, M) rows)]) of an NPZ file of 1-D arrays."""
    try:
        archive = np.load(path, allow_pickle=False)
    except Exception as e:  # noqa: BLE001 -- any failure to open it is the user's file
        raise ValueError(f"{path}: not a readable NPZ file ({type(e).__name__}: {e})") from None
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise ValueError(f"{path}: a single .npy array, expected an NPZ archive (numpy.savez) of {_EXPECTED}")
    with archive:
        names = list(archive.files)
        for name in ("x", "y"):
            if name not in names:
                raise ValueError(f"{path}: no array {name!r} (arrays: {', '.join(names) or 'none'}); {_EXPECTED}")
        used = [c for c in COORDINATES if c in names]
        arrays = {}
        for name in used + (["demo"] if "demo" in names else []):
            try:
                arrays[name] = archive[name]
            except ValueError as e:  # object arrays need pickle, which is not allowed
                raise ValueError(f"{path}: array {name!r} cannot be read without pickle ({e})") from None
    n = len(arrays["x"]) if arrays["x"].ndim == 1 else None
    for name, a in arrays.items():
        if a.ndim != 1 or len(a) != n:
            raise ValueError(f"{path}: array {name!r} has shape {a.shape}, expected ({n if n is not None else 'N'},) "
                             "like x (one value per sample)")
    if n == 0:
        raise ValueError(f"{path}: no samples (array 'x' is empty)")
    columns = []
    for name in used:
        a = arrays[name]
        if a.dtype.kind not in "iuf":
            raise ValueError(f"{path}: array {name!r} has dtype {a.dtype}, expected numbers")
        a = a.astype(float)
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise ValueError(f"{path}: array {name!r} row {bad[0]} is {a[bad[0]]}, expected a finite number")
        columns.append(a)
    labels = None
    if "demo" in arrays:
        d = arrays["demo"]
        if d.dtype.kind == "f" and np.all(np.isfinite(d)) and np.all(d == np.round(d)):
            d = d.astype(np.int64)  # whole-number floats (a data frame's ids) as integers
        if d.dtype.kind not in "iuUS":
            raise ValueError(f"{path}: array 'demo' has dtype {d.dtype}"
                             + (" with values that are not whole numbers" if d.dtype.kind == "f" else "")
                             + ", expected integer or string labels")
        labels = [v.decode() if isinstance(v, bytes) else v.item() if hasattr(v, "item") else v for v in d]
    rows_of = lambda members: f" (rows {members[0]}-{members[-1]})"  # noqa: E731
    return names, _split(labels, np.column_stack(columns), rows_of)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
