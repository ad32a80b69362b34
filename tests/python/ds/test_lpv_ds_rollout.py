"""LpvDS.rollout runs without the GIL (issue 11): its memory is bounded (max_steps whose trajectory
would exceed 256 MiB is refused) and Ctrl-C stops it with KeyboardInterrupt."""
import inspect
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from dshumanoid._core.ds import LpvDS


def stable_ds(M, K, seed):
    """Stable for P = I by construction: A_k = -(S S' + 0.3 I) + W, W skew."""
    rng = np.random.default_rng(seed)
    attractor = rng.normal(size=M)
    A, sigma = [], []
    for _ in range(K):
        S, R, C = 0.2 * rng.normal(size=(M, M)), rng.normal(size=(M, M)), rng.normal(size=(M, M))
        A.append(-(S @ S.T + 0.3 * np.eye(M)) + 0.5 * (R - R.T))
        sigma.append(0.3 * C @ C.T + 0.05 * np.eye(M))
    return LpvDS(np.full(K, 1.0 / K), attractor + rng.uniform(-2, 2, size=(K, M)), np.array(sigma), np.array(A), attractor)


def test_max_steps_beyond_the_memory_bound_is_refused():
    """max_steps=2_000_000_000 with tolerance=1e-300 used to grow memory without bound."""
    ds = stable_ds(2, 3, seed=0)
    with pytest.raises(ValueError, match=r"LpvDS integrate: max_steps is 2000000000: its trajectory of up to "
                                         r"2000000001 x 2 doubles would exceed the limit of 256 MiB "
                                         r"\(max_steps <= 16777215 for M = 2\)"):
        ds.rollout(np.ones(2), max_steps=2_000_000_000, tolerance=1e-300)
    with pytest.raises(ValueError, match=r"max_steps <= 1677720 for M = 20\)"):
        stable_ds(20, 2, seed=1).rollout(np.ones(20), max_steps=1677721)
    # the bound itself is allowed (this rollout converges long before it)
    path = ds.rollout(np.ones(2), max_steps=16777215, tolerance=1e-3)
    assert np.linalg.norm(path[-1] - ds.attractor) < 1e-3


CHILD = textwrap.dedent("""
    import time
    import numpy as np
    from dshumanoid._core.ds import LpvDS
    from dshumanoid._core.learn import evaluate_rollouts, lpv_rollouts
""") + inspect.getsource(stable_ds) + textwrap.dedent("""
    # M = 20, K = 60: ~10-30 us a step, so the longest allowed rollout (1.67 M steps) takes >10 s
    ds = stable_ds(20, 60, seed=2)
    x0 = ds.attractor + 5.0
    print("started", flush=True)
    t0 = time.monotonic()
    try:
        CALL
        print(f"finished after {time.monotonic() - t0:.1f} s", flush=True)
    except KeyboardInterrupt:
        print(f"interrupted after {time.monotonic() - t0:.1f} s", flush=True)
    print("rows after:", ds.rollout(x0, dt=1e-3, max_steps=10).shape[0], flush=True)
""")


@pytest.mark.parametrize("call", [
    "ds.rollout(x0, dt=1e-3, max_steps=1_677_720, tolerance=1e-300)",
    "lpv_rollouts(ds, x0[None, :], dt=1e-3, max_steps=1_677_720, tolerance=1e-300)",
    "evaluate_rollouts(ds, [np.tile(x0, (30, 1))], dt=1e-3, max_steps=1_677_720, tolerance=1e-300)",
])
def test_ctrl_c_interrupts_a_long_rollout(call):
    """LpvDS.rollout and the learning metrics' rollouts (lpv_rollouts, evaluate_rollouts)."""
    proc = subprocess.Popen([sys.executable, "-c", CHILD.replace("CALL", call)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "started", proc.stderr.read()
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err[-3000:]
    assert out.splitlines()[0].startswith("interrupted after"), out  # not "finished": the signal stopped it
    assert out.splitlines()[1] == "rows after: 11"  # the module still works afterwards
