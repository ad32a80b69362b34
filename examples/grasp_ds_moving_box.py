"""Both hands reach a box that moves, through the virtual object (eqs. 3, 6, 13), without a robot:
the DS alone, with the hands' positions and orientations integrated from its velocities."""
import numpy as np

import dshumanoid as dsh


def box_motion(t):
    """Box pose and twist at time t [s]: 5 cm/s to the left, turning at 0.2 rad/s."""
    angle = 0.2 * t
    return (np.array([0.30, -0.10 + 0.05 * t, 0.60]), np.array([np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2)]),
            np.array([0.0, 0.05, 0.0]), np.array([0.0, 0.0, 0.2]))


standing = (np.array([[0.10, 0.17, 0.50], [0.10, -0.17, 0.50]]), np.tile([1.0, 0.0, 0.0, 0.0], (2, 1)))
box = dsh.ds.BoxGraspParameters([0.10, 0.20, 0.10], approach_offset=0.05)
r = dsh.ds.grasp_rollout(box_motion, box=box, hands0=standing, standing=standing, reachable=lambda t: True,
                         dt=0.005, duration=8.0)
error = np.linalg.norm(r["hands"][-1] - r["grasp"][-1], axis=1).max()
print(f"after 8 s: tau_x = {r['tau_x'][-1]:.3f}, hands {error * 1e3:.2f} mm from the moving grasp points")
assert error < 0.01
