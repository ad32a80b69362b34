import os
from pathlib import Path

import numpy as np
import pytest

import dshumanoid as dsh
from dshumanoid import models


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
