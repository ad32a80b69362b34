"""Settings and parameter classes of the bindings pickle and deep-copy with every field (a state of
{field: value}); a state with a field missing or unknown, or a value the class refuses, is named."""
import copy
import multiprocessing
import pickle

import numpy as np
import pytest

from dshumanoid._core.control import EstimatorSettings, GraspControllerSettings, LimbDescription, RobotDescription
from dshumanoid._core.ds import BoxGraspParameters, BoxGraspState, GraspDs, SyncVariable, VirtualObjectDs, WalkDs
from dshumanoid._core.ik import ForceTracking, TaskSpec


DESCRIPTION = """name: other
base_frame: base
base_forward: [0.0, 1.0, 0.0]
imu_frame: imu
pelvis_frame: pelvis
torso_frame: torso
head_frame: skull
feet:
  left:  {frame: a, ft_sensor: b, ft_frame: c}
  right: {frame: d, ft_sensor: e, ft_frame: f}
hands:
  left:  {frame: g, ft_sensor: h, ft_frame: i}
  right: {frame: j, ft_sensor: k, ft_frame: l}
"""


def changed_instances():
    """One instance of each class with every field away from its default."""
    g = GraspControllerSettings()
    for name, value in dict(dt=0.002, ik_iterations=3, feasibility_iterations=4, check_period=0.05, reach_tolerance=0.03,
                            reach_orientation_tolerance=0.4, approach_tolerance=0.04, grasp_time=1.5, lift_height=0.2,
                            lift_duration=3.0, release_time=0.5, auto_grasp=False, auto_lift=False,
                            collision_check=False, collision_hold_chains=False, ik_collision_distance=0.03, ik_collision_margin=0.01, box_size=np.array([0.1, 0.3, 0.2]), approach_offset=0.07,
                            hand_drop=0.03, support_clearance=0.02, closing_rate=4.0, sync_rate=3.0, F_max=12.0, k_F=0.004, k_G=1.5, max_offset=0.1,
                            hold_admittance=0.01, hold_deadband=2.0, max_pull=20.0, pull_time=0.2, follow_lag=0.03, max_speed=0.2, max_bow=0.3, servo_stiffness=250.0, slip_distance=0.02, slip_gain=1.5,
                            max_squeeze=30.0, slip_angle=0.1, lost_distance=0.06, lost_angle=0.4, place_speed=0.04, place_depth=0.2, place_share=0.6, place_reach=0.05, place_level_rate=0.3,
                            servo_damping=20.0, step_time=0.5, swing_height=0.04, sideways_lift=0.1, com_lead=0.02, trunk_tilt_gain=0.5, swing_level_gain=0.5,
                            walk_speed_limits=np.array([0.2, 0.1, 0.5]), walk_velocity_rate=np.array([1.0, 2.0, 3.0]),
                            footstep_feedback=False, max_footstep_adjustment=0.05, feedback_after_steps=3,
                            walk_start_steps=3, walk_stop_steps=3, step_width=0.15, swing_weight=5.0,
                            error_bias_rate=0.1, feedback_deadband=0.02, walk_compliance=0.3,
                            walk_compliance_deadband=0.05, walk_landing_correction_rate=0.2).items():
        setattr(g, name, value)
    e = EstimatorSettings()
    e.imu_frame, e.foot_frames, e.foot_ft_frames, e.contact_on, e.contact_off = "chest", ["a", "b"], ["c", "d"], 50.0, 25.0
    sync = SyncVariable(0.25, -0.5)
    box_state = BoxGraspState()
    box_state.axis, box_state.expansion = 2, 0.3
    rot = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    return [
        g, e, sync, box_state,
        BoxGraspParameters([0.2, 0.1, 0.3], approach_offset=0.02, closing_rate=3.0, axis_hysteresis=0.2,
                           grasp_R_left_hand=rot, grasp_R_right_hand=rot.T, hand_drop=0.02,
                           support_clearance=0.01),
        VirtualObjectDs(A_x=-3.0 * np.eye(3), A_q=-5.0 * np.eye(3)),
        GraspDs(A_x=-0.7 * np.eye(3), A_q=-2.0 * np.eye(3), sync_rate=5.0),
        WalkDs(A=np.diag([-0.7, -0.4]), target=[1.0, 2.0], heading_gain=3.0, max_speed=0.2, max_turn_rate=0.5),
        ForceTracking(k_F=0.01, F_max=10.0, k_G=1.0, max_offset=0.1),
        TaskSpec("reach", "frame_position", "l_hand", [1.0, 2.0, 3.0], [True, False, True], 1e-2,
                 reference_frame="chest", active=False),
        RobotDescription.from_yaml_string(DESCRIPTION),
        RobotDescription.from_yaml_string(DESCRIPTION).hands[1],
    ]


def default_of(obj):
    """The instance of obj's class with default values."""
    if isinstance(obj, LimbDescription):
        return RobotDescription().hands[1]
    return {BoxGraspParameters: lambda: BoxGraspParameters([0.1, 0.1, 0.1]),
            TaskSpec: lambda: TaskSpec("task", "frame_pose")}.get(type(obj), type(obj))()


def fields(obj):
    """Every public data attribute of the object's class (the properties pybind11 defines)."""
    return sorted(n for n in dir(type(obj)) if not n.startswith("_") and isinstance(getattr(type(obj), n), property))


def plain(x):
    """A field's value as comparable Python data (limbs as tuples, arrays as nested lists)."""
    if isinstance(x, LimbDescription):
        return (x.frame, x.ft_sensor, x.ft_frame)
    if isinstance(x, (list, tuple)):
        return [plain(e) for e in x]
    return np.asarray(x).tolist() if isinstance(x, np.ndarray) else x


def assert_same(a, b):
    assert type(a) is type(b) and a is not b
    for name in fields(a):
        x, y = plain(getattr(a, name)), plain(getattr(b, name))
        assert x == y and type(x) is type(y), (name, x, y)


@pytest.mark.parametrize("obj", changed_instances(), ids=lambda o: type(o).__name__)
def test_pickle_and_deepcopy_keep_every_field(obj):
    state = obj.__getstate__()
    readable = set(fields(obj))
    # the state holds every field (a new attribute left out of the state fails here)
    assert set(state) == readable
    # every field away from its default: one the unpickling dropped would fail the comparison below
    default = default_of(obj)
    same_as_default = [n for n in state if plain(getattr(default, n)) == plain(getattr(obj, n))]
    assert not same_as_default
    assert_same(obj, pickle.loads(pickle.dumps(obj)))
    assert_same(obj, copy.deepcopy(obj))


def rebuild(obj, state):
    fresh = type(obj).__new__(type(obj))
    fresh.__setstate__(state)
    return fresh


@pytest.mark.parametrize("obj", changed_instances(), ids=lambda o: type(o).__name__)
def test_missing_and_unknown_fields_are_named(obj):
    name = type(obj).__name__
    state = dict(obj.__getstate__())
    first = sorted(state)[0]
    missing = {k: v for k, v in state.items() if k != first}
    with pytest.raises(ValueError, match=rf"^{name} pickle state: missing field\(s\) '{first}'; expected exactly: "):
        rebuild(obj, missing)
    with pytest.raises(ValueError, match=rf"^{name} pickle state: unknown field\(s\) 'bogus', 'other'; expected exactly: "):
        rebuild(obj, dict(state, bogus=1, other=2))
    with pytest.raises(ValueError, match=rf"^{name} pickle state: missing field\(s\) '{first}'; unknown field\(s\) 'bogus';"):
        rebuild(obj, dict(missing, bogus=1))
    with pytest.raises(ValueError, match=rf"^{name} pickle state must be a dict of fields, got list"):
        rebuild(obj, [1, 2])


@pytest.mark.parametrize("cls,field,value,message", [
    (GraspControllerSettings, "dt", "fast", r"^GraspControllerSettings pickle state: field 'dt' has the wrong type or size \(str\)$"),
    (EstimatorSettings, "foot_frames", ["only one"], r"^EstimatorSettings pickle state: field 'foot_frames' has the wrong type or size \(list\)$"),
    (SyncVariable, "tau", None, r"^SyncVariable pickle state: field 'tau' has the wrong type or size \(NoneType\)$"),
    (BoxGraspParameters, "size", [0.1, -0.1, 0.1], r"^BoxGraspParameters pickle state: box size must be positive and finite$"),
    (TaskSpec, "type", "flying", r"^TaskSpec pickle state: unknown IK task type 'flying'"),
    (WalkDs, "max_speed", "x", r"^WalkDs pickle state: __init__\(\): argument 'max_speed' must be a number, got str$"),
])
def test_values_the_class_refuses_are_named(cls, field, value, message):
    obj = next(o for o in changed_instances() if type(o) is cls)
    state = dict(obj.__getstate__(), **{field: value})
    with pytest.raises(ValueError, match=message):
        rebuild(obj, state)


def settings_in_worker(settings, description):
    return settings.dt, list(settings.box_size), description.feet[0].frame


def test_settings_cross_to_a_spawned_worker():
    s = changed_instances()[0]
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        dt, box, foot = pool.apply(settings_in_worker, (s, RobotDescription()))
    assert dt == 0.002 and box == [0.1, 0.3, 0.2] and foot == "l_sole"
