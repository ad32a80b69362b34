"""dshumanoid.walking: the 3LP bindings (shapes, units as documented), the exact transitions against
scipy (expm of the augmented matrix, solve_ivp of the accelerations), the periodic gait, the time
projection's gains, the refit from the iCub URDF, pickling, and errors naming the argument."""
import pickle
import subprocess
import sys

import numpy as np
import pytest

import dshumanoid as dsh
from dshumanoid import models
from dshumanoid import walking as w


@pytest.fixture(scope="module")
def model():
    return w.ThreeLp()


def random_state(rng, side):
    return w.ThreeLpState(swing=rng.uniform(-0.2, 0.2, 2), pelvis=rng.uniform(-0.05, 0.05, 2),
                          swing_velocity=rng.uniform(-0.5, 0.5, 2), pelvis_velocity=rng.uniform(-0.3, 0.3, 2), side=side)


def random_inputs(rng):
    return w.ThreeLpInputs(hip_torque=rng.uniform(-5, 5, 2), hip_torque_ramp=rng.uniform(-10, 10, 2),
                           ankle_torque=rng.uniform(-3, 3, 2), ankle_torque_ramp=rng.uniform(-3, 3, 2),
                           leading_ankle_torque=rng.uniform(-3, 3, 2), pelvis_force=rng.uniform(-20, 20, 2),
                           torso_torque=rng.uniform(-4, 4, 2))


def test_shapes_and_published_numbers(model):
    C = model.single_support_coefficients
    assert C.shape == (2, 5) and model.double_support_coefficients.shape == (5,)
    # rows (s'', p''), columns (s, p, H2, M3 + T1, F1): the papers' p'' = 16.018 p + 3.4065 s + ...
    np.testing.assert_allclose(C[1], [3.4065, 16.018, 0.0353, 0.0803, 0.0394], rtol=3e-3)
    np.testing.assert_allclose(C[0], [-30.306, 21.778, -0.9934, -0.0353, -0.0173], rtol=3e-3)
    ev = model.single_support_eigenvalues()
    assert ev.shape == (4,) and ev.dtype == np.complex128
    np.testing.assert_allclose(sorted(abs(ev.real)), [0, 0, 4.19, 4.19], atol=5e-3)
    assert model.single_support_system(0.4).shape == (12, 12)
    assert model.double_support_transition(0.1, 0.05).shape == (11, 11)
    assert model.parameters.total_mass == pytest.approx(27.66)
    assert w.ThreeLpState().as_array().shape == (4, 2)


@pytest.mark.parametrize("double_support", [False, True])
def test_transition_is_scipy_expm_of_the_augmented_system(model, double_support):
    scipy_linalg = pytest.importorskip("scipy.linalg")
    duration = 0.1 if double_support else 0.4
    system = model.double_support_system(duration) if double_support else model.single_support_system(duration)
    transition = model.double_support_transition if double_support else model.single_support_transition
    for t in (duration, 0.3 * duration):
        np.testing.assert_allclose(transition(duration, t), scipy_linalg.expm(system * t), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("double_support", [False, True])
def test_transition_matches_solve_ivp_of_the_accelerations(model, double_support):
    integrate = pytest.importorskip("scipy.integrate")
    rng = np.random.default_rng(4)
    duration = 0.08 if double_support else 0.35
    for side in (1, -1):
        x0, inputs = random_state(rng, side), random_inputs(rng)

        def rhs(t, y):
            state = w.ThreeLpState.from_array(y.reshape(4, 2), side)
            out = np.empty((4, 2))
            for axis in (0, 1):
                acc = model.accelerations(double_support, axis, state, inputs, duration, min(t, duration))
                out[:, axis] = [0.0 if double_support else y.reshape(4, 2)[2, axis], y.reshape(4, 2)[3, axis], *acc]
            return out.ravel()

        sol = integrate.solve_ivp(rhs, (0.0, duration), x0.as_array().ravel(), method="DOP853", rtol=1e-12, atol=1e-13)
        exact = (model.double_support if double_support else model.single_support)(x0, inputs, duration, duration)
        np.testing.assert_allclose(exact.as_array(), sol.y[:, -1].reshape(4, 2), atol=1e-9)


def test_periodic_gait_repeats(model):
    command = w.GaitCommand(velocity=[0.3, 0.1], timing=w.StepTiming(double_support_fraction=0.1))
    gait = w.periodic_gait(model, command)
    assert gait.residual < 1e-10
    state = gait.start[0]
    for k in (0, 1):
        step = model.step(state, gait.inputs[k], gait.timing)
        assert np.abs(step.touchdown.swing_velocity).max() < 1e-10
        state = step.next
    np.testing.assert_allclose(state.as_array(), gait.start[0].as_array(), atol=1e-10)
    assert gait.step_width == pytest.approx(2 * model.parameters.pw)


def test_time_projection_gains(model):
    tp = w.TimeProjection(model)
    assert tp.gain_table.shape == (201, 4)
    reference = {0.0: [0.229, 2.539, 0.033, 0.640], 0.5: [0.099, 0.796, 0.015, 0.292], 1.0: [0.999, -0.993, 0.015, -0.028]}
    for phase, K in reference.items():
        np.testing.assert_allclose(tp.gain(phase), K, atol=0.06)
    assert np.abs(tp.closed_loop_eigenvalues()).max() < 0.3
    slow = w.TimeProjection(model, w.TimeProjectionSettings(timing=w.StepTiming(step_time=0.5)))
    assert slow.gain(0.0)[1] == pytest.approx(4.13, abs=0.02)
    error = np.zeros((4, 2))
    error[1] = [0.01, 0.02]  # pelvis ahead and to the left of the nominal
    data = w.TimeProjectionData()
    out = tp.footstep_adjustment(0.0, error, data)
    assert out.shape == (2,)
    np.testing.assert_allclose(data.raw_adjustment, tp.gain(0.0)[1] * error[1], rtol=1e-12)
    np.testing.assert_allclose(out, [0.0248, 0.0496], atol=1e-3)  # step further out along the error
    error[3] = [1.0, -1.0]
    np.testing.assert_allclose(tp.footstep_adjustment(0.0, error), [0.1, -0.1])
    assert w.TimeProjection(model, w.TimeProjectionSettings(max_adjustment=0.2)).footstep_adjustment(0.0, error)[0] > 0.1


def test_refit_from_the_icub_urdf():
    icub = models.load_icub()
    q = models.standing_configuration(icub)
    p = w.ThreeLpParameters.from_robot(icub, q)
    assert p.total_mass == pytest.approx(icub.total_mass, abs=1e-9)
    assert icub.total_mass == pytest.approx(33.06, abs=0.01)
    assert 0.06 < p.pw < 0.08 and 0.4 < p.h1 < 0.55 and 0 < p.h2 < p.h1 and 4 < p.m2 < 9
    # the refit model still walks: its gains exist and its closed loop is fast
    tp = w.TimeProjection(w.ThreeLp(p))
    assert np.abs(tp.closed_loop_eigenvalues()).max() < 0.3


def test_pickle_round_trips():
    values = [w.ThreeLpParameters(m1=20.0, m2=6.0, h1=0.47, h2=0.22, h3=0.21, pw=0.07, I2=0.17, g=9.8),
              w.StepTiming(step_time=0.5, double_support_fraction=0.2),
              w.ThreeLpState(swing=[0.1, 0.2], pelvis=[0.01, 0.02], swing_velocity=[0.3, 0.4], pelvis_velocity=[0.5, 0.6],
                             side=-1),
              w.ThreeLpInputs(hip_torque=[1, 2], hip_torque_ramp=[3, 4], ankle_torque=[5, 6], ankle_torque_ramp=[7, 8],
                              leading_ankle_torque=[9, 10], pelvis_force=[11, 12], torso_torque=[13, 14]),
              w.TimeProjectionSettings(timing=w.StepTiming(step_time=0.3), lqr_exponent=1.5, max_adjustment=0.05,
                                       table_size=51, max_riccati_iterations=500, riccati_tolerance=1e-10)]
    for value in values:
        copy = pickle.loads(pickle.dumps(value))
        for name in (n for n in dir(value) if not n.startswith("_") and not callable(getattr(value, n))):
            a, b = getattr(value, name), getattr(copy, name)
            if isinstance(a, w.StepTiming):
                a, b = (a.step_time, a.double_support_fraction), (b.step_time, b.double_support_fraction)
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b), err_msg=f"{type(value).__name__}.{name}")


def test_errors_name_the_argument(model):
    tp = w.TimeProjection(model)
    with pytest.raises(ValueError, match=r"argument 'error' must have shape \(4, 2\)"):
        tp.footstep_adjustment(0.5, np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"error\[2, 1\] must be finite"):
        tp.footstep_adjustment(0.5, np.array([[0, 0], [0, 0], [0, np.nan], [0, 0]]))
    with pytest.raises(ValueError, match=r"phase must be in \[0, 1\], got 1.5"):
        tp.gain(1.5)
    with pytest.raises(ValueError, match="h2 .* must be less than h1"):
        w.ThreeLpParameters(h2=0.6)
    with pytest.raises(ValueError, match="m1 .* must be positive"):
        w.ThreeLp(w.ThreeLpParameters(m1=-1.0))
    with pytest.raises(ValueError, match="argument 'swing' must have shape"):
        w.ThreeLpState(swing=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="side must be"):
        w.ThreeLpState(side=0)
    with pytest.raises(ValueError, match="double_support_fraction must be in"):
        w.StepTiming(double_support_fraction=1.0)
    with pytest.raises(ValueError, match="step_width"):
        w.GaitCommand(step_width=-0.1)
    with pytest.raises(ValueError, match=r"velocity\[0\] must be finite"):
        w.periodic_gait(model, w.GaitCommand(velocity=[np.inf, 0.0]))
    with pytest.raises(RuntimeError, match="Riccati iteration did not converge in 2 iterations"):
        w.TimeProjection(model, w.TimeProjectionSettings(max_riccati_iterations=2))
    with pytest.raises(ValueError, match="sole frame 'nope'|'nope'"):
        w.ThreeLpParameters.from_robot(models.load_icub(), models.load_icub().neutral(), left_sole="nope")
    with pytest.raises(RuntimeError, match="overflowed"):
        model.single_support(w.ThreeLpState(), w.ThreeLpInputs(), 500.0, 500.0)


def test_huge_table_is_refused_without_hanging(tmp_path):
    # Regression: a table of 2^30 rows would take hours of matrix exponentials (or exhaust memory).
    code = ("import dshumanoid.walking as w\n"
            "try:\n    w.TimeProjectionSettings(table_size=2**30)\nexcept ValueError as e:\n    print(e)\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert "table_size must be in [2, 100000], got 1073741824" in p.stdout


def test_public_module():
    assert dsh.walking is w
    assert repr(w.TimeProjection) == "<class 'dshumanoid.walking.TimeProjection'>"
    assert {"ThreeLp", "TimeProjection", "periodic_gait"} <= set(w.__all__)
