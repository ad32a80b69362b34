"""Self-collision as IK constraints (IkSettings.collision_distance): the pair distance rows against finite
differences of FCL's distance, the IK's QP with them against quadprog, and solves that keep two bodies apart."""
import numpy as np
import pytest

import dshumanoid as dsh
from dshumanoid import models
from dshumanoid._core.collision import CollisionModel, min_distance

quadprog = pytest.importorskip("quadprog", reason="quadprog (PyPI) is a test dependency: install .[test]")

MARGIN = 0.005  # [m]


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    model = models.load_icub()
    q0 = models.standing_configuration(model)
    cmodel = CollisionModel.from_robot(model, cache_dir=str(tmp_path_factory.mktemp("collision")))
    d = model.create_data()
    dsh.forward_kinematics(model, d, q0)
    hands = [dsh.frame_placement(model, d, f)[:3, 3] for f in ("l_hand", "r_hand")]
    return model, q0, cmodel, hands


def distances(model, cmodel, q):
    """{(body_a, body_b): signed distance [m]} of every checked pair at q (FCL)."""
    d = model.create_data()
    dsh.forward_kinematics(model, d, q)
    return {(p.body_a, p.body_b): p.distance for p in min_distance(cmodel, cmodel.create_data(), model, d, 0)}


def hands_together(model, q0, cmodel, hands, collision_distance, gap=0.0):
    """Both hands sent to points `gap` apart between them (they cannot both get there)."""
    kw = dict(collision=cmodel, collision_distance=collision_distance, collision_margin=MARGIN) if collision_distance else {}
    ik = dsh.ik.WholeBodyIk(model, **kw)
    data = ik.create_data()
    ik.set_targets_from_configuration(data, q0)
    mid = 0.5 * (hands[0] + hands[1])
    ik.set_target(data, "left_hand", position=mid + [0.0, gap / 2, 0.0])
    ik.set_target(data, "right_hand", position=mid - [0.0, gap / 2, 0.0])
    return ik, data, ik.solve(data, q0)


def test_without_the_rows_the_hands_go_into_each_other_and_with_them_they_stop_at_the_margin(setup):
    model, q0, cmodel, hands = setup
    _, _, free = hands_together(model, q0, cmodel, hands, 0.0)
    assert free["collision_rows"] == 0
    assert distances(model, cmodel, free["q"])[("l_hand", "r_hand")] < -0.01  # centimetres deep
    _, _, kept = hands_together(model, q0, cmodel, hands, 0.03)
    assert kept["collision_rows"] >= 1 and not kept["collision_rows_dropped"]
    d = distances(model, cmodel, kept["q"])
    assert min(d.values()) >= MARGIN - 5e-4  # every pair, not only the hands (linearised rows: sub-mm)
    assert d[("l_hand", "r_hand")] < MARGIN + 0.005  # the hands still go as far as the margin lets them
    assert kept["hard_met"]  # the feet and CoM stay where they were


def test_a_start_in_collision_is_pushed_out(setup):
    model, q0, cmodel, hands = setup
    _, _, free = hands_together(model, q0, cmodel, hands, 0.0)
    ik = dsh.ik.WholeBodyIk(model, collision=cmodel, collision_distance=0.03, collision_margin=MARGIN)
    data = ik.create_data()
    ik.set_targets_from_configuration(data, free["q"])  # the targets hold them in each other
    out = ik.solve(data, free["q"])
    assert min(distances(model, cmodel, out["q"]).values()) >= MARGIN - 5e-4


def test_the_rows_match_finite_differences_of_the_pair_distances(setup, rng):
    model, q0, cmodel, hands = setup
    ik, data, near = hands_together(model, q0, cmodel, hands, 0.0, gap=0.17)  # hands ~1-2 cm apart
    q = near["q"]
    before = distances(model, cmodel, q)
    close = sorted((v, k) for k, v in before.items() if 0.0 < v < 0.05)
    assert close, "no pair within 5 cm to check"
    ik_c = dsh.ik.WholeBodyIk(model, collision=cmodel, collision_distance=0.05, collision_margin=MARGIN, collision_rows=20)
    dc = ik_c.create_data()
    ik_c.set_targets_from_configuration(dc, q)
    qp = ik_c.build_qp(dc, q, hard_as_soft=True)  # rows over all nv velocities (no base elimination)
    assert qp["C"].shape == (len(close), model.nv)
    np.testing.assert_allclose(MARGIN - qp["d"], [v for v, _ in close], atol=1e-12)  # d = margin - distance
    eps = 1e-6
    for _ in range(3):
        dq = rng.normal(size=model.nv)
        q_eps = dsh.integrate(model, q, dq, eps)
        after = distances(model, cmodel, q_eps)
        fd = np.array([(after[k] - v) / eps for v, k in close])
        np.testing.assert_allclose(qp["C"] @ dq, fd, rtol=1e-3, atol=1e-4)


def test_the_ik_qp_with_collision_rows_matches_quadprog(setup):
    model, q0, cmodel, hands = setup
    _, _, free = hands_together(model, q0, cmodel, hands, 0.0)
    ik = dsh.ik.WholeBodyIk(model, collision=cmodel, collision_distance=0.03, collision_margin=MARGIN)
    data = ik.create_data()
    ik.set_targets_from_configuration(data, q0)
    ik.set_target(data, "left_hand", position=0.5 * (hands[0] + hands[1]))
    qp = ik.build_qp(data, free["q"])
    assert qp["base_eliminated"] and len(qp["d"]) >= 1
    ours = dsh.ik.solve_qp(qp["H"], qp["g"], qp["A"], qp["b"], qp["lower"], qp["upper"], C=qp["C"], d=qp["d"])
    n = len(qp["g"])
    M = np.hstack([qp["A"].T, qp["C"].T, np.eye(n), -np.eye(n)])
    c = np.concatenate([qp["b"], qp["d"], qp["lower"], -qp["upper"]])
    ref = quadprog.solve_qp(qp["H"], -qp["g"], M, c, len(qp["b"]))[0]
    assert ours["status"] == "optimal"
    np.testing.assert_allclose(ours["x"], ref, atol=1e-7)
    assert np.all(qp["C"] @ ours["x"] >= qp["d"] - 1e-9)


@pytest.mark.parametrize("kw, shown", [
    (dict(collision_distance=0.03), "needs a CollisionModel"),
    (dict(collision_distance=-0.01), "collision_distance must be finite and >= 0"),
    (dict(collision=True, collision_distance=0.03, collision_margin=0.03), "collision_margin must be in"),
    (dict(collision=True, collision_distance=0.03, collision_rows=0), "collision_rows must be >= 1"),
])
def test_bad_collision_settings_are_refused_naming_them(setup, kw, shown):
    model, _, cmodel, _ = setup
    if kw.get("collision") is True:
        kw = {**kw, "collision": cmodel}
    with pytest.raises(ValueError, match=shown):
        dsh.ik.WholeBodyIk(model, **kw)


def test_min_distance_capped_lists_exactly_the_pairs_nearer_than_the_cap(setup):
    model, q0, cmodel, hands = setup
    _, _, near = hands_together(model, q0, cmodel, hands, 0.0, gap=0.17)
    d = model.create_data()
    dsh.forward_kinematics(model, d, near["q"])
    every = min_distance(cmodel, cmodel.create_data(), model, d, 0)
    for cap in (0.0, 0.017, 0.035):
        for n in (0, 2):
            capped = min_distance(cmodel, cmodel.create_data(), model, d, n, max_distance=cap)
            want = [(p.body_a, p.body_b) for p in every if p.distance < cap]
            assert [(p.body_a, p.body_b) for p in capped] == (want[:n] if n else want), (cap, n)
            for p, q in zip(capped, every):
                assert p.distance == pytest.approx(q.distance, abs=1e-12)
    assert any(0.0 < p.distance < 0.017 for p in every) and any(0.017 < p.distance < 0.035 for p in every)
