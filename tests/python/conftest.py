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


@pytest.fixture
def data(icub):
    return icub.create_data()


__all__ = ["dsh", "random_unit_quaternions"]
