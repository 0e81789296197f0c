"""`colcon build` of ros2_ws installs the node executables (and leaves the repo clean)."""
import os
import subprocess

import pytest

from tests.conftest import PY_PACKAGES as PACKAGES, build_leftovers

#: The node executables are mirrorbot_ros's console scripts.
EXES = {"mirrorbot_ros": ["sim", "teacher", "language", "student", "record", "play",
                          "mirrorbot"]}
#: Packages that install params files (share/<pkg>/config/*.yaml).
CONFIG = ["mirrorbot_ros", "mirrorbot_bringup"]


@pytest.mark.slow
def test_colcon_build_installs_the_node_executables(colcon_build):
    _, base, before = colcon_build
    for pkg, exes in EXES.items():
        for exe in exes:
            path = base / "install" / pkg / "lib" / pkg / exe
            assert path.is_file() and os.access(path, os.X_OK), path
    for pkg in PACKAGES:
        assert (base / "install" / pkg / "share" / pkg / "package.xml").is_file()
    for pkg in CONFIG:
        assert list((base / "install" / pkg / "share" / pkg / "config").glob("*.yaml"))
    # what `ros2 run mirrorbot_ros sim --help` would run, from the install space alone
    site = [str(p) for p in (base / "install").glob("*/lib/python3*/site-packages")]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(site))
    out = subprocess.run([str(base / "install/mirrorbot_ros/lib/mirrorbot_ros/sim"), "--help"],
                         env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "lockstep" in out.stdout and "rate_hz" in out.stdout
    assert build_leftovers() == before, "colcon left build files in the package folders"
