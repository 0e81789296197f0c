"""The scenario scripts a user runs (README, docs/ros.md) over real DDS, each end to end.

``scripts/train_online.sh``, ``scripts/perform_word.sh`` and ``scripts/recognise_live.sh``:
separate node processes started by ``scripts/run_system.sh``, in the test's own domain.
"""
import contextlib
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]


def _script(name, *args, env, timeout=300):
    return subprocess.run(["bash", str(ROOT / "scripts" / name), *args], env=env, cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


def test_train_online_sh_learns_every_step_and_stops(ros_env, tmp_path):
    from mirrorbot_student.models import load_model

    out = tmp_path / "student.npz"
    env = dict(ros_env, LOGDIR=str(tmp_path / "logs"))
    res = _script("train_online.sh", "--out", str(out), "--steps", "1500", "--recovery", "0.2",
                  "--recovery-run", "2", env=env)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "training complete; stopping" in res.stderr, res.stderr[-3000:]
    assert "recovery 0.2, runs of 2" in res.stderr
    trained = load_model(out)
    assert trained.n_steps_seen_ == 1500
    # the teacher injected recovery perturbations (about 0.2 x 2 per step), and the student
    # learned its 1500 demonstrated steps around them
    assert 300 < trained.training_["teacher_injected_steps"] < 1500
    assert (tmp_path / "logs" / "ros_log").is_dir()             # an absolute LOGDIR is kept
    bad = _script("train_online.sh", "--epochs", "3", env=env, timeout=30)
    assert bad.returncode == 2 and "unknown option --epochs" in bad.stderr


@pytest.mark.parametrize("alone", [False, True])
def test_perform_word_sh_prints_the_offline_episode(ros_env, tmp_path, weights, alone):
    """``perform_word.sh [--network-only] pick W START``: the result line is the very episode
    the model performs offline from START, with or without the controller memories."""
    from mirrorbot_sim.frame import perceived_to_world
    from mirrorbot_student.evaluate import network_only, student_policy
    from mirrorbot_student.models import load_model
    from mirrorbot_teacher.behaviours import run_episode

    from tests.test_nodes import pick_start

    model = load_model(weights)
    start, _ = pick_start(model)
    with network_only(model) if alone else contextlib.nullcontext():
        off = run_episode("pick", tuple(float(v) for v in perceived_to_world(*start)),
                          student_policy(model))
    env = dict(ros_env, LOGDIR=str(tmp_path / "logs"))
    args = (["--network-only"] if alone else []) + ["pick", str(weights), str(start)]
    res = _script("perform_word.sh", *args, env=env)
    how = "network only" if alone else "with the controller memories"
    expect = (f"'pick': {'success' if off.success else 'failure'} after {off.steps} steps "
              f"({off.collisions} collisions, ended by ")
    assert res.returncode == 0 and expect in res.stdout and how in res.stdout, (
        res.stdout, res.stderr[-2000:], off)


def test_recognise_live_sh_prints_each_behaviour_beside_the_answer(ros_env, tmp_path, weights):
    env = dict(ros_env, LOGDIR=str(tmp_path / "logs"))
    out = tmp_path / "stdout.txt"

    def said():
        return [x for x in out.read_text().splitlines() if x.startswith("teacher did")]

    with open(out, "w") as f:
        proc = subprocess.Popen(["bash", str(ROOT / "scripts" / "recognise_live.sh"),
                                 str(weights)], env=env, cwd=ROOT, stdout=f,
                                stderr=subprocess.PIPE, text=True, start_new_session=True)
        end = time.monotonic() + 120
        try:
            while len(said()) < 6 and time.monotonic() < end and proc.poll() is None:
                time.sleep(0.2)
        finally:
            os.killpg(proc.pid, signal.SIGINT)
            _, err = proc.communicate(timeout=60)
    lines = said()
    assert len(lines) >= 6, (lines, err[-3000:])
    pattern = re.compile(r"teacher did '(\w+)'\s+student recognised '(\w*)'\s+"
                         r"(ok|WRONG|\(saw none of its steps\))$")
    parsed = [pattern.match(x) for x in lines]
    assert all(parsed), lines
    assert all((m[1] == m[2]) == (m[3] == "ok") for m in parsed), lines
    # the shipped student recognises ~97 % of episodes (one answer out of step: ~0 %)
    assert sum(m[3] == "ok" for m in parsed) >= 4, lines
