"""Crashes: with --respawn, SIGKILL each node in turn (seeded order and moments) while the
system learns online; the loop resumes, the student's save always loads, and nothing is lost
beyond the steps since the last save (real processes over DDS, loopback only)."""
import os
import random
import signal
import subprocess
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[1]


def _node_pids(root_pid):
    """node name -> pid of the `mirrorbot NODE` processes under ``root_pid``."""
    out, todo = {}, [root_pid]
    while todo:
        pid = todo.pop()
        try:
            kids = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
        except OSError:
            continue
        for k in map(int, kids):
            todo.append(k)
            try:
                argv = Path(f"/proc/{k}/cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            words = [a.decode() for a in argv if a]
            if len(words) >= 3 and words[1].endswith("/mirrorbot") and words[2] in (
                    "sim", "teacher", "language", "student"):
                out[words[2]] = k
    return out


def _saved_steps(path):
    from mirrorbot_student.models import load_model
    try:
        return load_model(path).n_steps_seen_
    except FileNotFoundError:
        return 0


def _wait(pred, timeout, what, log):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return
        time.sleep(0.3)
    pytest.fail(f"{what} within {timeout} s:\n{log()}")


def test_sigkill_each_node_with_respawn_the_loop_resumes(ros_env, tmp_path):
    out = tmp_path / "student.npz"
    env = dict(ros_env, LOGDIR=str(tmp_path / "logs"))
    script = subprocess.Popen(
        ["bash", str(ROOT / "scripts/run_system.sh"), "--lockstep", "--mode", "train", "--out",
         str(out), "--total-steps", "300000", "--respawn", "--student-arg", "save_every:=500",
         "--student-arg", "publish_activations:=false"], env=env, cwd=ROOT,
        stdout=open(tmp_path / "script.log", "w"), stderr=subprocess.STDOUT,
        start_new_session=True)

    def log():
        logs = sorted((tmp_path / "logs").glob("*.log"))
        return "\n".join(f"--- {p.name}\n{p.read_text(errors='replace')[-1500:]}" for p in logs) \
            + "\n--- script\n" + (tmp_path / "script.log").read_text()[-2000:]

    rng = random.Random(15)
    order = ["student", "teacher", "sim", "language"]
    rng.shuffle(order)
    try:
        _wait(lambda: _saved_steps(out) >= 500, 120, "a first save", log)
        for name in order:
            time.sleep(rng.uniform(0.5, 3.0))        # a seeded random moment
            pids = _node_pids(script.pid)
            assert name in pids, (name, pids)
            before = _saved_steps(out)
            os.kill(pids[name], signal.SIGKILL)
            old = pids[name]
            _wait(lambda n=name, o=old: _node_pids(script.pid).get(n) not in (None, o), 30,
                  f"{name} respawned", log)
            # the loop resumes: the student learns on (a save at least two save periods
            # later, so at least one period of steps was learned after the kill)
            _wait(lambda b=before: _saved_steps(out) >= b + 1000, 90,
                  f"the loop resumed after {name} was killed", log)
            assert script.poll() is None, log()
        text = (tmp_path / "logs" / "student.log").read_text()
        assert "steps learned" in text
    finally:
        os.killpg(script.pid, signal.SIGTERM)
        script.wait(60)
    assert _saved_steps(out) > 0       # the save always loads
    assert not _node_pids(script.pid)
