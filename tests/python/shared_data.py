"""The original project's data beside the repository (../shared/data) or $DSH_SHARED_DATA: read,
never copied. A bare clone has none: tests that need it skip, saying why, except on CI (CI=true),
where the folder is beside the checkout and a missing one is a failure."""
import os
from pathlib import Path

import pytest

ON_CI = os.environ.get("CI", "").lower() == "true"


def shared_data_dir() -> Path:
    """The shared data folder's path (it may not exist)."""
    default = Path(__file__).resolve().parents[2] / ".." / "shared" / "data"
    return Path(os.environ.get("DSH_SHARED_DATA", default)).resolve()


def require_shared_data(sub: str = "") -> Path:
    """The shared data folder (or its subfolder `sub`); skips the calling test without it, fails it on CI."""
    path = shared_data_dir() / sub
    if not path.is_dir():
        message = (f"the original project's data folder {path} is not there (a clone of the repository alone "
                   f"has none): set DSH_SHARED_DATA to the folder holding {sub or 'icub-assistant-models'}/ "
                   "to run these tests")
        if ON_CI:
            pytest.fail("CI=true: " + message)
        pytest.skip(message)
    return path
