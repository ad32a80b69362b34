"""`dshumanoid bench ik`: the whole-body IK of the iCub with all tasks, on the same random reachable
targets, ours against an independent QP solver (DAQP and quadprog through qpsolvers) for one QP,
and against pink (Pinocchio + DAQP, its fastest solver here) for the full IK to convergence.

Targets: the placements of random upper-body postures (arms, torso, neck halfway to a uniform
sample within limits), so every task is exactly reachable. One QP = the first Gauss-Newton step
from the standing posture, as the IK builds it: over the joints, with the base velocity solved
exactly from the hard left foot (`build_qp`'s base elimination); the full QP over all nv
velocities (each foot as hard position + orientation tasks, which keeps the base) is timed too,
in C++. Pink solves the same tasks with its soft costs (weights squared:
pink's cost multiplies the error) and the feet as equality constraints; its CoM x/y get cost
1e3 since pink has no per-row hard CoM.

Threads: IK solves (one WholeBodyIk, one IkData per thread; solve releases the GIL) from 1 and
from 2 Python threads, throughput ratio, best of a few alternated rounds (the machine may be
shared: on 2 free cores the ratio approaches 2)."""
from __future__ import annotations

import json
import os
import platform
import threading
import time

import numpy as np

from . import stats_us, time_call
from .. import models
from .._core import ik as dik

UPPER_BODY = ("shoulder", "elbow", "wrist", "torso", "neck")


def _targets(model, q0, n, rng):
    idx = np.array([i for i, name in enumerate(model.joint_names) if any(k in name for k in UPPER_BODY)])
    out = []
    for _ in range(n):
        q = q0.copy()
        q[7 + idx] = 0.5 * q0[7 + idx] + 0.5 * rng.uniform(model.lower_limits[idx], model.upper_limits[idx])
        out.append(q)
    return out


def _pink_solver(urdf, q_targets_pin, q0_pin):
    import pinocchio as pin
    import pink
    from pink.tasks import ComTask, FrameTask, PostureTask

    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    data = model.createData()
    w = np.sqrt  # pink's cost multiplies the error: cost = sqrt(our weight)
    feet = [FrameTask(f, 1.0, 1.0) for f in ("l_sole", "r_sole")]
    hands = [FrameTask(f, w(1.0), w(1.0)) for f in ("l_hand", "r_hand")]
    orientations = [FrameTask(f, 0.0, w(0.01)) for f in ("root_link", "chest", "head")]
    com = ComTask([w(1e3), w(1e3), w(0.01)])
    posture = PostureTask(w(1e-4))
    tasks = hands + orientations + [com, posture]

    def solve(q_target_pin, max_iterations=50):
        target_conf = pink.Configuration(model, data, q_target_pin)
        for t in feet + hands + orientations:
            t.set_target_from_configuration(target_conf)
        com.set_target_from_configuration(target_conf)
        posture.set_target_from_configuration(target_conf)
        conf = pink.Configuration(model, data, q0_pin.copy())
        for it in range(max_iterations):
            v = pink.solve_ik(conf, tasks, dt=1.0, solver="daqp", damping=1e-6, constraints=feet, safety_break=False)
            conf.integrate_inplace(v, 1.0)
            if np.abs(v).max() < 1e-10:
                break
        hand_error = max(np.linalg.norm(t.compute_error(conf)) for t in hands)
        return it + 1, hand_error

    return solve


def tasks_without_base_elimination():
    """The default tasks with each foot as hard position + orientation tasks: the same QP without
    the base elimination (which needs one 6-row hard pose task)."""
    tasks = []
    for t in dik.default_humanoid_tasks():
        if t.name.endswith("_foot"):
            tasks += [dik.TaskSpec(t.name + "_position", "frame_position", t.frame, hard=[True]),
                      dik.TaskSpec(t.name + "_orientation", "frame_orientation", t.frame, hard=[True])]
        else:
            tasks.append(t)
    return tasks


def thread_throughput(ik, q0, targets, threads: int, solves: int) -> float:
    """IK solves per second from `threads` Python threads, each with its own IkData (set to its
    own targets once) solving `solves` times from q0, all started together."""
    datas = []
    for k in range(threads):
        data = ik.create_data()
        ik.set_targets_from_configuration(data, targets[k % len(targets)])
        ik.solve(data, q0)  # first solve outside the timing (warm caches, sized memory)
        datas.append(data)
    barrier = threading.Barrier(threads + 1)

    def work(data):
        barrier.wait()
        for _ in range(solves):
            ik.solve(data, q0)

    workers = [threading.Thread(target=work, args=(d,)) for d in datas]
    for w in workers:
        w.start()
    barrier.wait()
    t0 = time.perf_counter()
    for w in workers:
        w.join()
    return threads * solves / (time.perf_counter() - t0)


def threads_benchmark(ik, q0, targets, solves: int = 300, rounds: int = 3) -> dict:
    """1 vs 2 threads, alternated `rounds` times; the best throughput of each (least disturbed)."""
    one, two = [], []
    for _ in range(rounds):
        one.append(thread_throughput(ik, q0, targets, 1, solves))
        two.append(thread_throughput(ik, q0, targets, 2, solves))
    return {"solves_per_thread": solves, "rounds": rounds, "cpus": os.cpu_count(),
            "one_thread_solves_per_s": max(one), "two_threads_solves_per_s": max(two),
            "ratio_two_vs_one_thread": max(two) / max(one),
            "all_rounds_solves_per_s": {"one": one, "two": two}}


def run(samples: int = 100, seed: int = 0, repeats: int = 5) -> dict:
    import qpsolvers

    model = models.load_icub()
    q0 = models.standing_configuration(model)
    ik = dik.WholeBodyIk(model)
    data = ik.create_data()
    rng = np.random.default_rng(seed)
    targets = _targets(model, q0, samples, rng)
    times = {k: [] for k in ("ours_qp", "daqp_qp", "quadprog_qp", "ours_ik", "pink_ik")}
    agree_qp, iterations, pink_iterations, hand_errors, pink_hand_errors = 0.0, [], [], [], []
    to_pin = lambda q: np.r_[q[:3], q[[4, 5, 6, 3]], q[7:]]  # noqa: E731
    pink_solve = _pink_solver(models.icub_urdf(), None, to_pin(q0))
    for q_target in targets:
        ik.set_targets_from_configuration(data, q_target)
        qp = ik.build_qp(data, q0)
        H, g, A, b, lo, hi = qp["H"], qp["g"], qp["A"], qp["b"], qp["lower"], qp["upper"]
        ours = dik.solve_qp(H, g, A, b, lo, hi)
        ref = qpsolvers.solve_qp(H, g, A=A, b=b, lb=lo, ub=hi, solver="daqp")
        agree_qp = max(agree_qp, float(np.abs(ours["x"] - ref).max()))
        times["ours_qp"].append(time_call(lambda: dik.solve_qp(H, g, A, b, lo, hi), repeats))
        times["daqp_qp"].append(time_call(lambda: qpsolvers.solve_qp(H, g, A=A, b=b, lb=lo, ub=hi, solver="daqp"), repeats))
        times["quadprog_qp"].append(time_call(lambda: qpsolvers.solve_qp(H, g, A=A, b=b, lb=lo, ub=hi, solver="quadprog"),
                                              repeats))
        t0 = time.perf_counter_ns()
        r = ik.solve(data, q0)
        times["ours_ik"].append((time.perf_counter_ns() - t0) / 1e3)
        iterations.append(r["iterations"])
        hand_errors.append(max(r["residuals"]["left_hand"], r["residuals"]["right_hand"]))
        t0 = time.perf_counter_ns()
        it, err = pink_solve(to_pin(q_target))
        times["pink_ik"].append((time.perf_counter_ns() - t0) / 1e3)
        pink_iterations.append(it)
        pink_hand_errors.append(err)
    from .._core import bench as core_bench

    ik_full = dik.WholeBodyIk(model, tasks_without_base_elimination())
    data_full = ik_full.create_data()
    cpp_qp, cpp_qp_warm, cpp_qp_full = [], [], []
    for q_target in targets[: min(samples, 50)]:
        ik.set_targets_from_configuration(data, q_target)
        qp = ik.build_qp(data, q0)
        args = (qp["H"], qp["g"], qp["A"], qp["b"], qp["lower"], qp["upper"], 200)
        cpp_qp.append(core_bench.time_qp(*args))
        cpp_qp_warm.append(core_bench.time_qp(*args, warm=True))
        ik_full.set_targets_from_configuration(data_full, q_target)
        qp = ik_full.build_qp(data_full, q0)
        cpp_qp_full.append(core_bench.time_qp(qp["H"], qp["g"], qp["A"], qp["b"], qp["lower"], qp["upper"], 200))
        full_size = (len(qp["g"]), len(qp["b"]))
    result = {"benchmark": "ik", "robot": model.name, "nv": model.nv, "samples": samples, "seed": seed,
              "hard_rows": int(len(b)), "qp_variables": int(len(g)), "full_qp_variables": full_size[0],
              "full_qp_hard_rows": full_size[1], "machine": platform.machine(), "python": platform.python_version(),
              "max_abs_diff_qp_vs_daqp": agree_qp, "ours_cpp_qp": stats_us(cpp_qp),
              "ours_cpp_qp_warm": stats_us(cpp_qp_warm), "ours_cpp_qp_full": stats_us(cpp_qp_full),
              "ours_iterations_median": float(np.median(iterations)),
              "pink_iterations_median": float(np.median(pink_iterations)),
              "ours_max_hand_error": float(np.max(hand_errors)), "pink_max_hand_error": float(np.max(pink_hand_errors))}
    result.update({k: stats_us(v) for k, v in times.items()})
    result["ik_threads"] = threads_benchmark(ik, q0, targets, solves=max(100, 10 * samples))
    result["ratio_qp_vs_daqp"] = result["ours_qp"]["median_us"] / result["daqp_qp"]["median_us"]
    result["ratio_qp_cpp_vs_daqp_python"] = result["ours_cpp_qp"]["median_us"] / result["daqp_qp"]["median_us"]
    result["ratio_ik_vs_pink"] = result["ours_ik"]["median_us"] / result["pink_ik"]["median_us"]
    return result


def format_table(r: dict) -> str:
    lines = [f"whole-body IK benchmark: {r['robot']} (nv={r['nv']}; QP over {r['qp_variables']} variables with {r['hard_rows']} "
             f"equality rows, base eliminated), {r['samples']} reachable targets",
             f"{'case':<52}{'median us':>10}{'p95 us':>10}"]
    rows = [("one QP, ours (C++, timed in C++)", "ours_cpp_qp"),
            ("one QP, ours, warm-started (C++), as in the IK loop", "ours_cpp_qp_warm"),
            (f"one full QP ({r['full_qp_variables']} var., {r['full_qp_hard_rows']} eq.), ours (C++)", "ours_cpp_qp_full"),
            ("one QP, ours (from Python)", "ours_qp"),
            ("one QP, DAQP (qpsolvers, Python)", "daqp_qp"), ("one QP, quadprog (qpsolvers, Python)", "quadprog_qp"),
            ("full IK to convergence, ours (one Python call)", "ours_ik"), ("full IK to convergence, pink + DAQP", "pink_ik")]
    for label, key in rows:
        lines.append(f"  {label:<50}{r[key]['median_us']:10.1f}{r[key]['p95_us']:10.1f}")
    lines.append(f"  ratio one QP ours/DAQP (both from Python)        {r['ratio_qp_vs_daqp']:10.3f}")
    lines.append(f"  ratio full IK ours/pink                          {r['ratio_ik_vs_pink']:10.3f}")
    lines.append(f"  QP solutions ours vs DAQP: max |dx| = {r['max_abs_diff_qp_vs_daqp']:.1e}")
    lines.append(f"  Gauss-Newton iterations (median): ours {r['ours_iterations_median']:.0f}, pink {r['pink_iterations_median']:.0f}")
    lines.append(f"  max hand error at the end: ours {r['ours_max_hand_error']:.1e} m|rad, pink {r['pink_max_hand_error']:.1e}")
    t = r["ik_threads"]
    lines.append(f"  IK solves/s, 1 thread {t['one_thread_solves_per_s']:.0f}, 2 threads {t['two_threads_solves_per_s']:.0f} "
                 f"(same WholeBodyIk, one IkData each; {t['cpus']} CPUs, best of {t['rounds']}): "
                 f"ratio {t['ratio_two_vs_one_thread']:.2f}")
    return "\n".join(lines)


def main(json_output: bool = False, samples: int | None = None, seed: int = 0) -> int:
    r = run(samples=samples or 100, seed=seed)
    print(json.dumps(r) if json_output else format_table(r))
    return 0
