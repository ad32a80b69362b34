"""Forward kinematics of the iCub standing, then the whole-body IK moving the left hand 5 cm forward and 5 cm up
while both feet stay where they are (eqs. 16-17)."""
import numpy as np

import dshumanoid as dsh

model = dsh.models.load_icub()
q = dsh.models.standing_configuration(model)
data = model.create_data()
dsh.forward_kinematics(model, data, q)
hand = dsh.frame_placement(model, data, "l_hand")[:3, 3]
print(f"left hand at {np.round(hand, 3)} m, CoM at {np.round(dsh.center_of_mass(model, data), 3)} m")

ik = dsh.ik.WholeBodyIk(model)
ik_data = ik.create_data()
ik.set_targets_from_configuration(ik_data, q)       # every task holds its current value...
ik.set_active(ik_data, "posture", False)            # ...except the posture regulariser
ik.set_target(ik_data, "left_hand", position=hand + [0.05, 0.0, 0.05])
result = ik.solve(ik_data, q)
dsh.forward_kinematics(model, data, result["q"])
reached = dsh.frame_placement(model, data, "l_hand")[:3, 3]
print(f"IK {result['status']} in {result['iterations']} iterations; "
      f"hand error {np.linalg.norm(reached - hand - [0.05, 0, 0.05]) * 1e3:.3f} mm")
assert result["status"] == "converged"
