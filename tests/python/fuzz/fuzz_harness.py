"""The fuzz suite's worker process and its verdict on an answer (used by conftest and the tests)."""
import json
import os
import select
import subprocess
import sys
from pathlib import Path

WORKER = Path(__file__).with_name("worker.py")
CASE_TIMEOUT_S = 30.0  # a case slower than this is a hang
STARTUP_TIMEOUT_S = 300.0  # the worker's imports (slow on a loaded machine) are not a case


class Worker:
    """The worker process; run(case) -> its answer, or {"status": "crash" | "hang", ...}."""

    def __init__(self, tmp: Path):
        self.tmp = tmp
        self.cases = 0
        self.proc = None
        self.start()

    def start(self):
        env = dict(os.environ, DSH_FUZZ_TMP=str(self.tmp))
        self.proc = subprocess.Popen([sys.executable, str(WORKER)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, env=env, bufsize=1)
        ready, _, _ = select.select([self.proc.stdout], [], [], STARTUP_TIMEOUT_S)
        line = self.proc.stdout.readline() if ready else ""
        if line.strip() != "ready":
            self.proc.kill()
            err = self.proc.stderr.read()[-2000:]
            self.proc.wait()
            raise RuntimeError(f"fuzz worker did not start within {STARTUP_TIMEOUT_S:.0f} s: {line!r} {err}")

    def run(self, case: dict) -> dict:
        self.cases += 1
        try:
            self.proc.stdin.write(json.dumps(case, allow_nan=True) + "\n")
            self.proc.stdin.flush()
        except BrokenPipeError:
            pass
        ready, _, _ = select.select([self.proc.stdout], [], [], CASE_TIMEOUT_S)
        line = self.proc.stdout.readline() if ready else ""
        if line:
            return json.loads(line)
        hang = not ready
        self.proc.kill()
        err = self.proc.stderr.read()[-3000:]
        code = self.proc.wait()
        self._close_pipes()
        self.start()
        return {"status": "hang" if hang else "crash", "returncode": code, "stderr": err}

    def _close_pipes(self):
        for f in (self.proc.stdin, self.proc.stdout, self.proc.stderr):
            try:
                f.close()
            except BrokenPipeError:
                pass

    def close(self):
        self._close_pipes()
        self.proc.wait(timeout=30)



def judge(answer: dict, case: dict, allowed=("ValueError",)):
    """The process survived, answered in time, and either succeeded or raised an allowed error
    with a message (not pybind11's generic one, never one that prints a whole input array)."""
    shown = json.dumps(case)[:1500]
    assert answer["status"] not in ("crash", "hang"), f"{answer['status']}: {answer}\ncase: {shown}"
    if answer["status"] == "error":
        assert answer["type"] in allowed, f"{answer['type']}: {answer['message'][:1500]}\ncase: {shown}"
        msg = answer["message"]
        assert msg.strip(), f"empty error message\ncase: {shown}"
        assert "incompatible function arguments" not in msg, f"pybind11's generic error: {msg[:800]}\ncase: {shown}"
        assert len(msg) < 2000, f"a message that prints the input ({len(msg)} characters)\ncase: {shown}"
    return answer
