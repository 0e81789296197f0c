"""Online learning through the live topics equals offline learning on a recording of it.

Over real DDS, separate processes: the lock-step loop runs while `mirrorbot record` records
the teacher's topics and a student learns online; a second student is trained offline
(`mirrorbot train --bag`) on that recording with the same seed and block, and both weight
files must hold identical arrays, bit for bit.
"""
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from mirrorbot_ros import contract

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]

#: Before the teacher demonstrates: every step topic's writer matched to the student and the
#: recorder (and the sim / the teacher), and the student's readers matched to the writers.
STEP_ENDPOINTS = contract.watching_matched(["/student"], listeners=1)    # +the recorder


def _spawn(cmd, env, log):
    with open(log, "w") as f:
        return subprocess.Popen(cmd, env=env, cwd=log.parent, start_new_session=True, stdout=f,
                                stderr=subprocess.STDOUT)


def _wait_text(log, text, proc, timeout):
    end = time.monotonic() + timeout
    while text not in log.read_text(errors="replace"):
        assert proc.poll() is None and time.monotonic() < end, log.read_text()
        time.sleep(0.2)


def _wait_exit(system, name, timeout):
    end = time.monotonic() + timeout
    while system.procs[name].poll() is None:
        assert time.monotonic() < end, system.report()
        time.sleep(0.2)
    return system.procs[name].returncode


@pytest.mark.parametrize("model,config,total,extra,teacher", [
    # data init from the first 2000 steps (a first block longer than the others); a teacher
    # demonstrating recoveries (the student learns only its demonstrated steps, online and
    # from the bag); then the choice among the five candidate layers (a short practice)
    ("single", "best", 3000, {"candidate_validation_episodes": 3, "init_block": 2000},
     {"recovery": 0.1, "recovery_run": 2.0, "seed": 5}),
    # HM, then the SOM phase live, then the choice among the three SOM maps (a short practice)
    ("hierarchical", "best", 1500, {"som_steps": 1500, "som_validation_episodes": 3}, {}),
])
def test_online_student_equals_offline_student_on_the_recording(system, probe, tmp_path, model,
                                                                config, total, extra, teacher):
    from mirrorbot_ros.processes import CLI
    from mirrorbot_student.models import load_model

    online, offline, bag = tmp_path / "online.npz", tmp_path / "offline.npz", tmp_path / "bag"
    block = 500
    recorder = _spawn([*CLI, "record", "--out", str(bag), "--wait", "0"], system.env,
                      tmp_path / "record.log")
    try:
        system.start("student", mode="train", model=model, config=config, total_steps=total,
                     seed=3, block=block, out=str(online), save_every=0,
                     exit_when_trained=True, publish_activations=False, **extra)
        system.wait_log("student", "student ready", 120)
        _wait_text(tmp_path / "record.log", "recording /teacher/behaviour ", recorder, 60)
        system.start("sim", lockstep=True, seed=4, log_every=0.0)
        system.start("teacher", **teacher)
        # The teacher demonstrates once it is told a word, and it is told only when the
        # sim's and the teacher's writers and the student's readers report each other
        # matched (a volatile reader matched late misses what came before; a fixed sleep
        # was not enough on a loaded machine).
        system.wait_log("teacher", " ready; words", 60)
        probe.wait_matched(STEP_ENDPOINTS)
        system.start("language", seed=4)
        assert _wait_exit(system, "student", 240) == 0
        assert "training complete" in system.log("student")
        # the node says which map / layer the learner kept, and why
        what = "SOM map \\d of 3" if model == "hierarchical" else "candidate layer \\d of 5"
        assert re.search(what + r" kept: network-only success go/pick/lift",
                         system.log("student"))
        if model == "hierarchical":     # and which read-out practised best (best: practised)
            assert re.search(r"SOM read-out '(kept|union|mean)' practised best: kept [\d./]+, "
                             r"union [\d./]+, mean [\d./]+", system.log("student"))
    finally:
        if recorder.poll() is None:
            os.killpg(recorder.pid, signal.SIGINT)
        recorder.wait(60)
        system.stop_all()
    assert recorder.returncode == 0, (tmp_path / "record.log").read_text()
    res = system.run("train", "--model", model, "--config", config, "--bag", str(bag),
                     "--steps", str(total), "--seed", "3", "--block", str(block), "--no-progress",
                     "--out", str(offline), *sum((["--set", f"{k}={v}"] for k, v in extra.items()),
                                                 []), timeout=300)
    assert res.returncode == 0, res.stderr
    a, b = load_model(online), load_model(offline)
    assert a.training_["stream_sha1"] == b.training_["stream_sha1"]   # the same steps
    assert a.n_steps_seen_ == b.n_steps_seen_ == total + extra.get("som_steps", 0)
    for name in a.ARRAYS:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    if model == "hierarchical":        # the SOM keys compared above are learned, not zeros
        assert a.som_key_count_.sum() == 0.2 * extra["som_steps"]
        # both chose among three maps (som_validation_ above, and so the map kept) when the
        # SOM steps ended
        assert a.som_map_choice() is not None and a.som_others_w_.shape[0] == 2
        # the maps started 300 SOM steps apart (som_stagger 0.2 of 1500), live as offline,
        # and both practised the read-outs alike (som_readout_validation_ above); all three
        # maps answer unless the kept map alone did best (som_readout "practised")
        assert [a.som_offset(k) for k in range(3)] == [0, 300, 600]
        choice = a.som_readout_choice()
        assert choice is not None and choice == b.som_readout_choice()
        assert len(a.answering_maps()) == (1 if choice["readout"] == "kept" else 3)
    else:                              # likewise among five layers when total_steps ended
        assert a.candidate_choice() is not None and a.candidates_w_td_.shape[0] == 4
    # the trainer injected nothing itself; the teacher's injected steps were skipped alike
    assert a.params["recovery"] == b.params["recovery"] == 0.0
    injected = a.training_.get("teacher_injected_steps", 0)
    assert injected == b.training_.get("teacher_injected_steps", 0)
    assert (injected > 0) == bool(teacher)
    assert a.training_["block"] == b.training_["block"] == block
    if "init_block" in extra:      # the node's parameter reached the model, as --set did
        assert a.training_["init_block"] == b.training_["init_block"] == extra["init_block"]
        assert a.params["init_block"] == b.params["init_block"] == extra["init_block"]
