"""The example LPV-DS shipped with the package: stable for its P (checked here numerically, not by the
loader), converges from its demonstrations' starts along their paths, and is what its generator
(dshumanoid.learn.example) makes, so the shipped file cannot go stale."""
import numpy as np

import dshumanoid as dsh
from dshumanoid.learn import example


def test_the_shipped_model_loads_and_meets_the_lyapunov_conditions():
    ds = dsh.models.example_lpvds()
    assert ds.M == 2 and 1 <= ds.K <= 20
    assert np.all(np.linalg.eigvalsh(ds.P) > 0)
    for k, A in enumerate(ds.A):  # A_k' P + P A_k <= -eps I with fit_lpvds' eps = 1e-3
        assert np.linalg.eigvalsh(A.T @ ds.P + ds.P @ A).max() <= -1e-3 * (1 - 1e-9), k
    np.testing.assert_array_equal(ds.attractor, [0.0, 0.0])


def test_rollouts_from_the_demo_starts_follow_the_demos_to_the_target():
    ds = dsh.models.example_lpvds()
    demos, _ = example.example_demonstrations()
    assert ds.starts.shape == (3, 2)
    for start, demo in zip(ds.starts, demos):
        np.testing.assert_allclose(start, demo[0], atol=1e-12)
        path = ds.rollout(start, 0.05, 4000, 1e-3)
        assert np.linalg.norm(path[-1] - ds.attractor) <= 1e-3
        V = ds.lyapunov(path)
        assert np.all(np.diff(V) <= 1e-12 * V[0])  # V decreases along the rollout
        off_demo = np.min(np.linalg.norm(path[:, None, :] - demo[None], axis=2), axis=1)
        assert off_demo.max() < 0.06, off_demo.max()  # [m]: the flow reproduces the demonstrated path


def test_the_demonstrations_are_smooth_and_consistent():
    positions, velocities = example.example_demonstrations(dt=0.05)
    for p, v in zip(positions, velocities):
        np.testing.assert_allclose(np.gradient(p, 0.05, axis=0)[1:-1], v[1:-1], atol=2e-3)  # v = dp/dt [m/s]
        np.testing.assert_allclose(p[-1], [0.0, 0.0], atol=1e-12)
        np.testing.assert_allclose(v[[0, -1]], 0.0, atol=1e-12)
        assert 0.3 < np.linalg.norm(v, axis=1).max() < 0.5  # a walking speed [m/s]


def test_the_shipped_file_is_what_the_generator_writes(tmp_path):
    assert example.main([str(tmp_path / "model.yml")]) == 0
    regenerated = dsh.ds.LpvDS.load(tmp_path / "model.yml")
    shipped = dsh.models.example_lpvds()
    assert regenerated.K == shipped.K
    x = np.vstack(example.example_demonstrations()[0])
    # the same model, not the same bits: NumPy releases move the fit's last digits (numpy 2.4: 1.3e-5 m/s)
    np.testing.assert_allclose(regenerated.velocity(x), shipped.velocity(x), rtol=0, atol=1e-4)  # [m/s]
