"""Grasp-DS (eqs. 3, 6, 9-12), sync parameter tau_x and box grasp points."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import dshumanoid as dsh
from dshumanoid.ds import BoxGraspParameters, BoxGraspState, GraspDs, GraspDsState, SyncVariable


def unit_quaternions(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def random_spd_negative(rng, scale=1.0):
    S = rng.normal(size=(3, 3))
    return -(S @ S.T + np.eye(3)) * scale


# --- tau_x ---------------------------------------------------------------------------------

def test_tau_x_is_c1_bounded_and_reaches_its_targets(rng):
    """Random reachability switching: tau in [0, 1]; tau_dot jumps shrink with dt (C1)."""
    switches = rng.uniform(0, 20, 30)
    max_jump, max_rate, w = {}, {}, 4.0
    for dt in (1e-3, 5e-4):
        s = SyncVariable()
        prev_dot, jumps, rates = 0.0, [], []
        for i in range(int(20 / dt)):
            target = float(np.sum(switches < i * dt) % 2 == 0)
            s.step(target, w, dt)
            assert 0.0 <= s.tau <= 1.0
            jumps.append(abs(s.tau_dot - prev_dot))
            rates.append(abs(s.tau_dot))
            prev_dot = s.tau_dot
        max_jump[dt], max_rate[dt] = max(jumps), max(rates)
    # A bounded second derivative: halving dt halves the largest one-tick change of tau_dot,
    # and |tau_ddot| = |w^2 e + 2 w tau_dot| <= w^2 + 2 w max|tau_dot| (|e| <= 1).
    assert max_jump[5e-4] < 0.6 * max_jump[1e-3]
    for dt in max_jump:
        assert max_jump[dt] <= (w**2 + 2 * w * max_rate[dt]) * dt


def test_tau_x_rises_from_rest_without_overshoot():
    s = SyncVariable()
    taus = []
    for _ in range(3000):
        s.step(1.0, 4.0, 1e-3)
        taus.append(s.tau)
    assert np.all(np.diff(taus) >= 0) and taus[-1] > 0.99 and max(taus) <= 1.0
    # closed form of the critically damped rise: 1 - (1 + w t) exp(-w t)
    t = 3.0
    assert taus[-1] == pytest.approx(1 - (1 + 4 * t) * np.exp(-4 * t), abs=1e-12)


# --- position grasp-DS (eq. 3) ---------------------------------------------------------------

def test_position_ds_converges_from_1000_states_to_the_blended_attractor(rng):
    A = random_spd_negative(rng)
    ds = GraspDs(A_x=A)
    x_v, x_star = np.array([0.3, 0.1, 0.6]), np.array([0.1, 0.15, 0.5])
    for tau in (0.0, 0.4, 1.0):
        attractor = tau * x_v + (1 - tau) * x_star
        X = rng.uniform(-1, 1, (1000, 3))
        V = 0.5 * np.sum((X - attractor) ** 2, axis=1)
        for _ in range(4000):
            X = X + 0.01 * ds.position_velocity(X, x_v, np.zeros(3), x_star, tau, 0.0)
            V_new = 0.5 * np.sum((X - attractor) ** 2, axis=1)
            assert np.all(V_new <= V + 1e-15)  # Prop. 1's Lyapunov function
            V = V_new
        np.testing.assert_allclose(X, np.broadcast_to(attractor, X.shape), atol=1e-6)


def test_position_ds_tracks_a_moving_target_and_a_moving_tau(rng):
    """d/dt V <= 0 exactly for V = |x - a(t)|^2 / 2 when a(t) and tau(t) move (eq. 3 feeds a_dot forward)."""
    ds = GraspDs()
    x_star = np.array([0.1, 0.15, 0.5])
    for _ in range(200):
        x = rng.uniform(-1, 1, 3)
        x_v, xdot_v = rng.uniform(-1, 1, 3), rng.normal(size=3)
        tau, tau_dot = rng.uniform(0, 1), rng.normal()
        a = tau * x_v + (1 - tau) * x_star
        a_dot = tau * xdot_v + tau_dot * (x_v - x_star)
        xdot = ds.position_velocity(x, x_v, xdot_v, x_star, tau, tau_dot)
        assert (x - a) @ (xdot - a_dot) <= 0.0
        np.testing.assert_allclose(xdot - a_dot, ds.A_x @ (x - a), atol=1e-14)


def test_tau_one_tracks_grasp_points_and_zero_the_standing_posture(rng):
    """eqs. 9-12: at tau = 1 the DS is eq. 9 about x_v, at tau = 0 eq. 11 about x*."""
    ds = GraspDs()
    x, x_v, xdot_v, x_star = (rng.normal(size=3) for _ in range(4))
    np.testing.assert_allclose(ds.position_velocity(x, x_v, xdot_v, x_star, 1.0, 0.0), xdot_v + ds.A_x @ (x - x_v))
    np.testing.assert_allclose(ds.position_velocity(x, x_v, xdot_v, x_star, 0.0, 0.0), ds.A_x @ (x - x_star))
    q, q_v, q_star = unit_quaternions(rng, 3)
    w_v = rng.normal(size=3)
    np.testing.assert_allclose(ds.orientation_velocity(q, q_v, w_v, q_star, 1),
                               w_v + ds.A_q @ dsh.ds.orientation_error(q, q_v))
    np.testing.assert_allclose(ds.orientation_velocity(q, q_v, w_v, q_star, 0), ds.A_q @ dsh.ds.orientation_error(q, q_star))


# --- orientation grasp-DS (eq. 6) -------------------------------------------------------------

def orientation_rollout(ds, Q, target, steps=3000, dt=0.01):
    Q = Q.copy()
    V = np.array([dsh.ds.orientation_lyapunov(q, target) for q in Q])
    for _ in range(steps):
        W = ds.orientation_velocity(Q, target, np.zeros(3), target, 1)
        Q = np.array([dsh.quat_integrate(q, w, dt) for q, w in zip(Q, W)])
        V_new = np.array([dsh.ds.orientation_lyapunov(q, target) for q in Q])
        assert np.all(V_new <= V + 1e-12), "eq. 27 Lyapunov function increased"
        V = V_new
    return Q


def test_orientation_ds_converges_from_1000_orientations_including_the_antipode(rng):
    ds = GraspDs(A_q=-3.0 * np.eye(3))
    target = unit_quaternions(rng, 1)[0]
    Q = unit_quaternions(rng, 1000)
    # near the antipode -target (same rotation, the paper's spurious equilibrium) and near a
    # half turn away (the hardest rotation), plus q vs -q copies
    near = [-target + 1e-6 * rng.normal(size=4) for _ in range(20)]
    half_turn = dsh.quat_multiply(np.array([0.0, 1.0, 0.0, 0.0]), target)
    near += [half_turn + 1e-6 * rng.normal(size=4) for _ in range(20)]
    Q[:40] = np.array(near) / np.linalg.norm(near, axis=1, keepdims=True)
    Q[40:80] = -Q[80:120]
    Q = orientation_rollout(ds, Q, target, steps=700, dt=0.02)
    R_target = Rotation.from_quat(target[[1, 2, 3, 0]])
    errors = [(Rotation.from_quat(q[[1, 2, 3, 0]]) * R_target.inv()).magnitude() for q in Q]
    assert max(errors) < 1e-4


def test_orientation_error_is_sign_invariant(rng):
    for q, t in zip(unit_quaternions(rng, 100), unit_quaternions(rng, 100)):
        np.testing.assert_allclose(dsh.ds.orientation_error(q, t), dsh.ds.orientation_error(q, -t), atol=1e-15)
        np.testing.assert_allclose(dsh.ds.orientation_error(-q, t), dsh.ds.orientation_error(q, t), atol=1e-15)


# --- both hands, one step at a time -------------------------------------------------------------

def test_step_integrates_eq16_and_switches_tau_q():
    ds = GraspDs()
    hands = np.array([[0.1, 0.15, 0.5], [0.1, -0.15, 0.5]])
    quats = np.tile([1.0, 0.0, 0.0, 0.0], (2, 1))
    state = GraspDsState(hands, quats)
    grasp = hands + [[0.2, 0, 0.1], [0.2, 0, 0.1]]
    twist = ds.step(state, grasp, quats, np.zeros((2, 3)), np.zeros((2, 3)), hands, quats, True, 0.01)
    assert state.tau_q == 1 and 0 < state.tau_x < 0.01
    np.testing.assert_allclose(state.positions, hands + 0.01 * twist[:, :3])
    # tau_x was still 0 during that tick: the hands moved only by the standing attractor (at rest)
    np.testing.assert_allclose(twist, 0.0, atol=1e-15)
    for _ in range(2000):
        ds.step(state, grasp, quats, np.zeros((2, 3)), np.zeros((2, 3)), hands, quats, True, 0.01)
    np.testing.assert_allclose(state.positions, grasp, atol=1e-6)
    for _ in range(2000):
        ds.step(state, grasp, quats, np.zeros((2, 3)), np.zeros((2, 3)), hands, quats, False, 0.01)
    assert state.tau_q == 0
    np.testing.assert_allclose(state.positions, hands, atol=1e-6)


def test_rollout_reaches_a_moving_box():
    box = BoxGraspParameters([0.1, 0.2, 0.1], approach_offset=0.05)

    def motion(t):  # the object translates at 5 cm/s and spins at 0.2 rad/s about z
        angle = 0.2 * t
        return (np.array([0.3, 0.05 * t, 0.6]), np.array([np.cos(angle / 2), 0, 0, np.sin(angle / 2)]),
                np.array([0.0, 0.05, 0.0]), np.array([0.0, 0.0, 0.2]))

    hands = (np.array([[0.1, 0.15, 0.5], [0.1, -0.15, 0.5]]), np.tile([1.0, 0, 0, 0], (2, 1)))
    r = dsh.ds.grasp_rollout(motion, box=box, hands0=hands, standing=hands, duration=12.0)
    assert r["tau_x"][-1] > 0.999 and r["tau_q"][-1] == 1
    np.testing.assert_allclose(r["virtual"][-1], r["object"][-1], atol=1e-3)
    np.testing.assert_allclose(r["hands"][-1], r["grasp"][-1], atol=2e-3)
    # the hands end on the faces (offset closed): half the grasped edge from the centre
    assert np.linalg.norm(r["hands"][-1, 0] - r["hands"][-1, 1]) == pytest.approx(0.2, abs=3e-3)


def angle_deg(q1, q2):
    return float(np.degrees(2 * np.arccos(min(1.0, abs(float(np.dot(q1, q2)))))))


def test_rollout_virtual_object_starts_at_the_hands_midpoint():
    """Sec. II-A: the replica centred between the hands; it stays put until the object is reachable
    (t = 1 s), then eq. 13 takes it to the object."""
    box = BoxGraspParameters([0.1, 0.2, 0.1])
    hands = (np.array([[0.1, 0.15, 0.5], [0.1, -0.15, 0.5]]), np.tile([1.0, 0, 0, 0], (2, 1)))
    x_o = np.array([0.35, 0.0, 0.6])
    r = dsh.ds.grasp_rollout(lambda t: (x_o, np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3)), box=box,
                             hands0=hands, standing=hands, reachable=lambda t: t >= 1.0, duration=5.0)
    np.testing.assert_allclose(r["virtual"][0], hands[0].mean(axis=0), atol=1e-12)
    waiting = r["t"] < 1.0
    np.testing.assert_allclose(r["virtual"][waiting], r["hands"][waiting].mean(axis=1), atol=1e-12)
    assert np.all(r["tau_x"][waiting] == 0.0)
    first = np.argmax(~waiting)
    np.testing.assert_allclose(r["virtual"][first], r["hands"][first].mean(axis=0), atol=1e-12)
    np.testing.assert_allclose(r["virtual"][-1], x_o, atol=1e-3)


@pytest.mark.parametrize("axis", [(0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.0, 0.6, 0.8)])
def test_rollout_tracks_an_object_turning_at_half_a_radian_per_second(axis):
    """eq. 13 with omega_o: the virtual object's orientation lags the object's by <= 1 deg."""
    axis = np.asarray(axis)

    def motion(t):
        return (np.array([0.3, 0.0, 0.6]), Rotation.from_rotvec(0.5 * t * axis).as_quat(scalar_first=True),
                np.zeros(3), 0.5 * axis)

    hands = (np.array([[0.1, 0.15, 0.5], [0.1, -0.15, 0.5]]), np.tile([1.0, 0, 0, 0], (2, 1)))
    r = dsh.ds.grasp_rollout(motion, box=BoxGraspParameters([0.1, 0.2, 0.1]), hands0=hands, standing=hands,
                             duration=4.0)
    late = r["t"] > 2.0
    lag = max(angle_deg(a, b) for a, b in zip(r["virtual_quaternions"][late], r["object_quaternions"][late]))
    assert lag <= 1.0, lag


def test_coordinated_grasp_bad_input_is_named_and_changes_nothing():
    g = dsh.ds.CoordinatedGrasp(BoxGraspParameters([0.1, 0.2, 0.1]))
    hands = np.array([[0.1, 0.15, 0.5], [0.1, -0.15, 0.5]])
    quats = np.tile([1.0, 0, 0, 0], (2, 1))
    state = dsh.ds.CoordinatedGraspState(hands, quats, [1.0, 0, 0, 0])
    args = dict(x_o=[0.3, 0, 0.6], q_o=[1.0, 0, 0, 0], v_o=np.zeros(3), w_o=np.zeros(3), standing_positions=hands,
                standing_quaternions=quats, reachable=True, closing=False, forward=[1.0, 0, 0], dt=0.005)
    g.step(state, **args)
    before = (state.virtual_object_position.copy(), state.ds.tau_x, state.ds.positions.copy())
    for key, value, match in (("w_o", [0.0, np.nan, 0.0], "w_o"), ("q_o", [1.0, 1.0, 0, 0], "q_o"),
                              ("dt", 0.0, "dt"), ("x_o", [np.inf, 0, 0], "x_o")):
        with pytest.raises(ValueError, match=match):
            g.step(state, **{**args, key: value})
        np.testing.assert_array_equal(state.virtual_object_position, before[0])
        assert state.ds.tau_x == before[1]
        np.testing.assert_array_equal(state.ds.positions, before[2])
    with pytest.raises(ValueError, match="object_quaternion"):
        dsh.ds.CoordinatedGraspState(hands, quats, [0.0, 0, 0, 0])


def test_coordinated_grasp_pickles_with_its_parameters():
    import pickle
    g = dsh.ds.CoordinatedGrasp(BoxGraspParameters([0.1, 0.2, 0.3], approach_offset=0.02),
                                grasp_ds=GraspDs(sync_rate=5.0), virtual_object_ds=dsh.ds.VirtualObjectDs(A_x=-3.0 * np.eye(3)))
    h = pickle.loads(pickle.dumps(g))
    np.testing.assert_array_equal(h.box.size, [0.1, 0.2, 0.3])
    assert h.box.approach_offset == 0.02 and h.grasp_ds.sync_rate == 5.0
    np.testing.assert_array_equal(h.virtual_object_ds.A_x, -3.0 * np.eye(3))


# --- box grasp points ---------------------------------------------------------------------------

def test_box_grasp_points_pick_the_faces_facing_the_hands(rng):
    box = BoxGraspParameters([0.3, 0.1, 0.2], approach_offset=0.0)
    for q in unit_quaternions(rng, 200):
        R = dsh.quat_to_matrix(q)
        state = BoxGraspState()
        g = box.points(state, np.zeros(3), q, np.zeros(3), np.zeros(3), np.array([0, 0.2, 0]), np.array([0, -0.2, 0]),
                       np.array([1.0, 0, 0]), False, 0.01)
        axis = g["axis"]
        assert axis == int(np.argmax(np.abs(R[1, :])))  # object axis most aligned with world y
        n = g["positions"][0] - g["positions"][1]
        assert np.linalg.norm(n) == pytest.approx(box.size[axis])
        assert n[1] > 0  # left grasp point on the left
        for h, side in ((0, -1), (1, 1)):  # grasp frame z points into the object
            Rg = dsh.quat_to_matrix(g["quaternions"][h])
            np.testing.assert_allclose(Rg[:, 2], side * n / np.linalg.norm(n), atol=1e-12)
            assert Rg[:, 0] @ [1, 0, 0] >= 0


def test_approach_offset_shrinks_while_closing():
    box = BoxGraspParameters([0.1, 0.1, 0.1], approach_offset=0.05, closing_rate=5.0)
    state = BoxGraspState()
    args = (np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3), np.array([0, 0.2, 0]),
            np.array([0, -0.2, 0]), np.array([1.0, 0, 0]))
    widths = []
    for _ in range(200):
        g = box.points(state, *args, True, 0.01)
        widths.append(np.linalg.norm(g["positions"][0] - g["positions"][1]))
    assert widths[0] == pytest.approx(0.1 + 2 * 0.05)
    assert np.all(np.diff(widths) < 0) and widths[-1] == pytest.approx(0.1, abs=2 * 0.05 * np.exp(-5 * 1.99) * 1.01)
    # the reported velocity is the derivative of the grasp point
    g = box.points(state, *args, True, 0.01)
    assert g["velocities"][0][1] == pytest.approx(-5.0 * 0.05 * state.expansion / np.exp(-5 * 0.01), rel=1e-9)


# --- bad input ----------------------------------------------------------------------------------

@pytest.mark.parametrize("A, message", [
    (np.eye(3), "negative definite"),
    (np.array([[-1.0, 0.5, 0], [0, -1, 0], [0, 0, -1]]), "symmetric"),
    (np.diag([-1.0, np.nan, -1.0]), "nan"),
])
def test_unstable_gains_are_refused(A, message):
    with pytest.raises(ValueError, match=message):
        GraspDs(A_x=A)
    with pytest.raises(ValueError, match=message):
        GraspDs(A_q=A)


def test_bad_states_are_refused():
    ds = GraspDs()
    with pytest.raises(ValueError, match="shape"):
        ds.position_velocity(np.zeros(4), np.zeros(3), np.zeros(3), np.zeros(3), 1.0, 0.0)
    with pytest.raises(ValueError, match="row 1 is not finite"):
        ds.position_velocity(np.array([[0, 0, 0], [np.nan, 0, 0]]), np.zeros(3), np.zeros(3), np.zeros(3), 1.0, 0.0)
    with pytest.raises(ValueError, match="unit quaternion"):
        ds.orientation_velocity(np.array([1.0, 1.0, 0, 0]), np.array([1.0, 0, 0, 0]), np.zeros(3), np.array([1.0, 0, 0, 0]), 1)
    state = GraspDsState(np.zeros((2, 3)), np.tile([1.0, 0, 0, 0], (2, 1)))
    bad = np.tile([1.0, 0, 0, 0], (2, 1))
    bad[1] = [2.0, 0, 0, 0]
    with pytest.raises(ValueError, match="right hand grasp quaternion must be unit"):
        ds.step(state, np.zeros((2, 3)), bad, np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)), bad * 0 + [1, 0, 0, 0],
                True, 0.01)
    with pytest.raises(ValueError, match="dt"):
        ds.step(state, np.zeros((2, 3)), np.tile([1.0, 0, 0, 0], (2, 1)), np.zeros((2, 3)), np.zeros((2, 3)),
                np.zeros((2, 3)), np.tile([1.0, 0, 0, 0], (2, 1)), True, 0.0)


# --- bad input (issue 11) --------------------------------------------------------------------

def test_orientation_helpers_refuse_non_unit_quaternions():
    q1 = np.array([1.0, 0, 0, 0])
    for bad in (np.array([2.0, 0, 0, 0]), np.array([np.nan, 0, 0, 1.0]), np.zeros(4)):
        with pytest.raises(ValueError, match=r"q = \(.*\) must be a finite unit quaternion"):
            dsh.ds.orientation_error(bad, q1)
        with pytest.raises(ValueError, match=r"q_target = \(.*\) must be a finite unit quaternion"):
            dsh.ds.orientation_lyapunov(q1, bad)
        with pytest.raises(ValueError, match=r"q_v = \(.*\) must be a finite unit quaternion"):
            GraspDs().orientation_velocity(q1, bad, np.zeros(3), q1, 1)


def test_position_velocity_refuses_tau_outside_0_1_and_nan_targets():
    d = GraspDs()
    x, z = np.zeros(3), np.zeros(3)
    for tau in (7.0, -0.1, np.nan):
        with pytest.raises(ValueError, match=r"tau = .* must be in \[0, 1\]"):
            d.position_velocity(x, z, z, z, tau, 0.0)
    with pytest.raises(ValueError, match=r"x_v = \(.*nan.*\) must be finite"):
        d.position_velocity(x, np.array([np.nan, 0, 0]), z, z, 0.5, 0.0)
    with pytest.raises(ValueError, match=r"tau_dot = .* must be finite"):
        d.position_velocity(x, z, z, z, 0.5, np.inf)
    v = d.position_velocity(np.ones(3), z, z, z, 1.0, 0.0)  # still answers good input
    assert np.all(np.isfinite(v)) and np.linalg.norm(v) > 0
