import os
from pathlib import Path

import numpy as np
import pytest

import dshumanoid as dsh
from dshumanoid import models

# With CI=true a missing test extra (pin, quadprog, python-fcl, cvxpy, ...) fails the module
# instead of skipping its oracle tests.
if os.environ.get("CI", "").lower() == "true":
    _importorskip = pytest.importorskip

    def _importorfail(modname, *args, **kwargs):
        try:
            return _importorskip(modname, *args, **kwargs)
        except pytest.skip.Exception as e:
            raise ImportError(f"CI=true: test dependency {modname!r} is missing ({e}); install '.[test]'") from None

    pytest.importorskip = _importorfail


@pytest.fixture(scope="session")
def icub():
    return models.load_icub()


@pytest.fixture(scope="session")
def icub_urdf():
    return models.icub_urdf()


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def random_unit_quaternions(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


@pytest.fixture(scope="session")
def shared_data():
    """The shared datasets beside the repository (../shared/data) or DSH_SHARED_DATA: read, never copied."""
    path = Path(os.environ.get("DSH_SHARED_DATA", Path(__file__).resolve().parents[2] / ".." / "shared" / "data")).resolve()
    if not path.is_dir():
        pytest.fail(f"shared datasets not found at {path}: set DSH_SHARED_DATA")
    return path


@pytest.fixture
def data(icub):
    return icub.create_data()


__all__ = ["dsh", "random_unit_quaternions"]
