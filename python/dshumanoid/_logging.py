"""The package logs on loggers under "dshumanoid" (library practice: a NullHandler on the root of
them, so nothing is printed unless the application configures logging). Functions with a
``verbose=True`` option make their INFO lines visible on stderr when the application did not
configure any handler of its own."""
from __future__ import annotations

import logging

ROOT = logging.getLogger("dshumanoid")
ROOT.addHandler(logging.NullHandler())
_stderr: logging.Handler | None = None


def _configured(logger: logging.Logger) -> bool:
    """True when a handler other than ours or a NullHandler would receive this package's records."""
    node: logging.Logger | None = logger
    while node is not None:
        if any(not isinstance(h, logging.NullHandler) and h is not _stderr for h in node.handlers):
            return True
        node = node.parent if node.propagate else None
    return False


def ensure_visible() -> None:
    """Show INFO records of the dshumanoid loggers on stderr unless the application handles them."""
    global _stderr
    if _configured(ROOT):
        return
    if _stderr is None:
        _stderr = logging.StreamHandler()
        _stderr.setFormatter(logging.Formatter("%(message)s"))
        ROOT.addHandler(_stderr)
    if ROOT.getEffectiveLevel() > logging.INFO:
        ROOT.setLevel(logging.INFO)
