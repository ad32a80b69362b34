"""Progress goes through logging (loggers under "dshumanoid"), not print: silent by default,
visible on stderr with verbose=True when the application configured nothing, and routed to the
application's handlers when it did."""
import logging
import subprocess
import sys

from dshumanoid.learn import example

SCRIPT = """
import logging, sys
from dshumanoid.learn import example
configure = sys.argv[1]
if configure == "app":
    logging.basicConfig(stream=sys.stdout, level=logging.INFO, format="APP %(name)s %(message)s")
positions, velocities = example.example_demonstrations(dt=0.2)
from dshumanoid.learn import fit_lpvds
fit_lpvds(positions, [0.0, 0.0], velocities=velocities, verbose=configure != "quiet")
"""


def run(mode):
    p = subprocess.run([sys.executable, "-c", SCRIPT, mode], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    return p.stdout, p.stderr


def test_verbose_without_logging_configured_prints_progress_to_stderr():
    out, err = run("plain")
    assert "[fit_lpvds] 3 demonstrations" in err and "[fit_lpvds] done in" in err
    assert "[fit_lpvds]" not in out


def test_not_verbose_is_silent():
    out, err = run("quiet")
    assert "[fit_lpvds]" not in out + err


def test_an_applications_logging_receives_the_records_instead():
    out, err = run("app")
    assert "APP dshumanoid.learn.fit [fit_lpvds] done in" in out
    assert "[fit_lpvds]" not in err  # not printed a second time by the package


def test_debug_records_without_verbose(caplog):
    with caplog.at_level(logging.DEBUG, logger="dshumanoid"):
        example.learn_example_lpvds(dt=0.2)
    assert any(r.name == "dshumanoid.learn.fit" and r.levelno == logging.DEBUG and "done in" in r.getMessage()
               for r in caplog.records)
