"""Fuzz suite harness: one worker process runs the cases (a crash or a hang is a failure of the
case, then the worker restarts), hypothesis generates them.

Default run (CI): hypothesis profile "ci", a fixed seed (derandomize) and a few hundred cases per
test, a few minutes in all. `pytest -m fuzz` selects only this suite and uses the profile "long"
(random seed, DSH_FUZZ_EXAMPLES cases per test, default 3000: about 9 min here; 10 000 for ~30 min).
"""
import os
from pathlib import Path

import pytest
from fuzz_harness import Worker
from hypothesis import HealthCheck, settings

_common = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                                      HealthCheck.function_scoped_fixture], print_blob=True)
settings.register_profile("ci", derandomize=True, max_examples=int(os.environ.get("DSH_FUZZ_CI_EXAMPLES", 120)),
                          **_common)
settings.register_profile("long", max_examples=int(os.environ.get("DSH_FUZZ_EXAMPLES", 3000)), **_common)


def pytest_configure(config):
    long_mode = "fuzz" in (config.getoption("markexpr", "") or "")
    settings.load_profile("long" if long_mode else "ci")


def pytest_collection_modifyitems(items):
    here = Path(__file__).parent
    for item in items:
        if here in Path(item.fspath).parents:
            item.add_marker(pytest.mark.fuzz)


@pytest.fixture(scope="session")
def worker(tmp_path_factory):
    w = Worker(tmp_path_factory.mktemp("fuzz"))
    yield w
    print(f"\nfuzz worker ran {w.cases} cases")
    w.close()
