"""Learn a stable LPV-DS (eqs. 19-20) from three planar demonstrations, check it numerically
(A_k' P + P A_k < 0 for every component) and roll it out from a new start."""
import numpy as np

from dshumanoid import learn
from dshumanoid.learn import example

positions, velocities = example.example_demonstrations()        # list of (N, 2) [m], [m/s]
fit = learn.fit_lpvds(positions, [0.0, 0.0], velocities=velocities, seed=0)
ds = fit.ds
worst = max(np.linalg.eigvalsh(A.T @ ds.P + ds.P @ A).max() for A in ds.A)
print(f"K = {ds.K} components; largest eigenvalue of A_k' P + P A_k: {worst:.3g} (< 0: stable)")
path = ds.rollout([-2.1, 1.0], 0.05, 4000, 1e-3)
print(f"rollout from (-2.1, 1.0): {len(path)} steps, ends {np.linalg.norm(path[-1]) * 1e3:.2f} mm from the target")
assert worst < 0 and np.linalg.norm(path[-1]) < 1e-3
