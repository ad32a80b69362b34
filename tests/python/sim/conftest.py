import pytest

from dshumanoid.sim import MujocoBackend


@pytest.fixture(scope="module")
def backend():
    """One simulated scene per test module (building it takes ~0.7 s); tests reset it first."""
    return MujocoBackend()
