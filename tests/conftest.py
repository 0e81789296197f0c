"""Shared test fixtures: a ROS environment of our own for every test run."""
import os
import random
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

# Loopback only, and a domain of this run's own so parallel runs don't hear each other.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
os.environ.setdefault("MPLBACKEND", "Agg")

_BASE_DOMAIN = random.Random(os.getpid()).randrange(1, 100)
_counter = {"n": 0}


@pytest.fixture
def ros_env(tmp_path):
    """Environment for child processes: loopback discovery and a fresh ROS_DOMAIN_ID per test.

    Domains 1..100 are cycled from a per-run random base, so two tests of one run never share
    a domain; each is leased for the test (``mirrorbot_ros.domains``: a lock file), so a
    concurrent run (another test suite, a script) never gets it either.
    """
    from mirrorbot_ros import domains

    _counter["n"] += 1
    held = domains.lease(start=1 + (_BASE_DOMAIN + _counter["n"]) % 100)
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(held.domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_LOG_DIR"] = str(tmp_path / "ros_log")
    env["PYTHONUNBUFFERED"] = "1"
    yield env
    held.release()


# ---------------------------------------------------------------- DDS system tests
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def system(ros_env, tmp_path):
    from mirrorbot_ros.processes import NodeProcesses

    env = dict(ros_env)
    env.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".venv" / "numba-cache"))
    s = NodeProcesses(env, tmp_path, cwd=tmp_path)
    yield s
    s.stop_all()


@pytest.fixture
def probe(ros_env):
    from mirrorbot_ros.processes import Probe

    p = Probe(ros_env["ROS_DOMAIN_ID"])
    yield p
    p.close()


@pytest.fixture(scope="session")
def weights(tmp_path_factory):
    """Trained single-layer weights: the shipped ones, else a small model trained here."""
    shipped = ROOT / "bags" / "weights" / "single.npz"
    if shipped.exists():
        return shipped
    from mirrorbot_student.models import make_model
    from mirrorbot_teacher.sequencer import demonstrations

    path = tmp_path_factory.mktemp("weights") / "single.npz"
    make_model("single", config="best", total_steps=30_000, seed=0).fit(
        demonstrations(30_000, seed=0)).save(path)
    return path


# ---------------------------------------------------------------- colcon (slow tests)
#: The ament_python packages (mirrorbot_interfaces is the CMake/rosidl one).
PY_PACKAGES = ["mirrorbot_sim", "mirrorbot_teacher", "mirrorbot_student", "mirrorbot_ros",
               "mirrorbot_bringup"]


def build_leftovers():
    """Build files colcon, setuptools or pytest could leave in the repository's folders."""
    found = set()
    for pkg in PY_PACKAGES:
        for pattern in ("build", "*.egg-info", "install", "log", ".pytest_cache"):
            found |= {str(p.relative_to(ROOT)) for p in (ROOT / pkg).glob(pattern)}
    for pattern in ("build", "install", "log"):
        found |= {str(p.relative_to(ROOT)) for p in (ROOT / "ros2_ws").glob(pattern)}
    return found


@pytest.fixture(scope="session")
def colcon_build(tmp_path_factory):
    """``colcon build`` of the whole ros2_ws into a temporary folder, once per run.

    (colcon, base folder, the leftovers before it): tests/test_colcon.py checks what it
    installed, tests/test_launch.py the launch files and ``colcon test``.  One build for both:
    it is the slowest step of either (the rosidl package most of it).
    """
    colcon = (shutil.which("colcon", path=str(Path(sys.executable).parent))
              or shutil.which("colcon"))
    if colcon is None:
        pytest.skip("colcon is not installed (pip install -e '.[test]')")
    for pkg in PY_PACKAGES:   # a broken setup.py fails colcon's package discovery obscurely
        src = (ROOT / pkg / "setup.py").read_text()
        try:
            compile(src, f"{pkg}/setup.py", "exec")
        except SyntaxError as exc:
            pytest.fail(f"{pkg}/setup.py does not parse: {exc}")
    base = tmp_path_factory.mktemp("colcon")
    before = build_leftovers()
    res = subprocess.run(
        [colcon, "--log-base", str(base / "log"), "build", "--base-paths", "src",
         "--build-base", str(base / "build"), "--install-base", str(base / "install")],
        cwd=ROOT / "ros2_ws", capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return colcon, base, before
