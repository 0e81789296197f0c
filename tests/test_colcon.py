"""`colcon build` of ros2_ws installs the node executables (and leaves the repo clean)."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: The ament_python packages; the node executables are mirrorbot_ros's console scripts.
PACKAGES = ["mirrorbot_sim", "mirrorbot_teacher", "mirrorbot_student", "mirrorbot_ros",
            "mirrorbot_bringup"]
EXES = {"mirrorbot_ros": ["sim", "teacher", "language", "student", "record", "play",
                          "mirrorbot"]}
#: Packages that install params files (share/<pkg>/config/*.yaml).
CONFIG = ["mirrorbot_ros", "mirrorbot_bringup"]


def _junk():
    """Build leftovers colcon/setuptools could write into the package folders."""
    found = set()
    for pkg in PACKAGES:
        for pattern in ("build", "*.egg-info", "install", "log"):
            found |= {str(p.relative_to(ROOT)) for p in (ROOT / pkg).glob(pattern)}
    return found


@pytest.mark.slow
def test_colcon_build_installs_the_node_executables(tmp_path):
    colcon = (shutil.which("colcon", path=str(Path(sys.executable).parent))
              or shutil.which("colcon"))
    if colcon is None:
        pytest.skip("colcon is not installed (pip install -e '.[test]')")
    for pkg in PACKAGES:   # a broken setup.py fails colcon's package discovery obscurely
        src = (ROOT / pkg / "setup.py").read_text()
        try:
            compile(src, f"{pkg}/setup.py", "exec")
        except SyntaxError as exc:
            pytest.fail(f"{pkg}/setup.py does not parse: {exc}")
    before = _junk()
    res = subprocess.run(
        [colcon, "--log-base", str(tmp_path / "log"), "build", "--base-paths", "src",
         "--build-base", str(tmp_path / "build"), "--install-base", str(tmp_path / "install")],
        cwd=ROOT / "ros2_ws", capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    for pkg, exes in EXES.items():
        for exe in exes:
            path = tmp_path / "install" / pkg / "lib" / pkg / exe
            assert path.is_file() and os.access(path, os.X_OK), path
    for pkg in PACKAGES:
        assert (tmp_path / "install" / pkg / "share" / pkg / "package.xml").is_file()
    for pkg in CONFIG:
        assert list((tmp_path / "install" / pkg / "share" / pkg / "config").glob("*.yaml"))
    # what `ros2 run mirrorbot_ros sim --help` would run, from the install space alone
    site = [str(p) for p in (tmp_path / "install").glob("*/lib/python3*/site-packages")]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(site))
    out = subprocess.run([str(tmp_path / "install/mirrorbot_ros/lib/mirrorbot_ros/sim"), "--help"],
                         env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "lockstep" in out.stdout and "rate_hz" in out.stdout
    assert _junk() == before, "colcon left build files in the package folders"
