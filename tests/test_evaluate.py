"""Evaluation figures and the train / evaluate commands on tiny runs."""
import json
import subprocess
import sys

import numpy as np
import pytest

from mirrorbot_student import evaluate as E
from mirrorbot_student.models import SingleLayerStudent, WORDS, encode_demos


def test_knn_votes_by_hand():
    tx = np.array([[0, 0], [0, 1], [5, 5], [5, 6], [5, 4]], np.float32)
    ty = np.array([0, 0, 1, 1, 1])
    q = np.array([[0, 0.4], [5, 5.2], [2, 2]], np.float32)
    p = E._knn_votes(tx, ty, q, (1, 3))
    assert p[1].tolist() == [0, 1, 0]
    assert p[3].tolist() == [0, 1, 0]   # (2,2): two of three nearest are class 0


def test_recognition_figures_on_a_fake_model():
    """A model that always reads back 'pick' gets exactly pick's share right."""
    from mirrorbot_student.codes import language_code

    class Always:
        def recognise(self, v, m):
            return np.tile(language_code("pick"), (len(v), 1))

    from mirrorbot_teacher.sequencer import demonstrations
    d = demonstrations(600, seed=3)
    Z, _ = encode_demos(d)
    y = np.array([WORDS.index(str(w)) for w in d["word"]])
    r = E.evaluate_recognition(Always(), Z, y, E._episode_ids(d))
    assert r["step_accuracy"] == pytest.approx(np.mean(y == 1))
    conf = np.array(r["confusion"])
    assert conf[:, 1].sum() == len(y) and conf.sum() == len(y)
    assert r["episode_accuracy"] == pytest.approx(np.mean(np.array(r["episode_confusion"])[1, 1]
                                                          / r["n_episodes"]))


def test_eval_stream_counts_episodes():
    d = E.eval_stream(5, seed=4)
    ep = np.asarray(d["episode"])
    starts = np.r_[0, np.nonzero(np.diff(ep))[0] + 1]
    words = np.asarray(d["word"]).astype(str)[starts]
    for w in WORDS:
        assert (words == w).sum() >= 5


@pytest.fixture(scope="module")
def tiny_weights(tmp_path_factory):
    from mirrorbot_teacher.sequencer import demonstrations
    p = tmp_path_factory.mktemp("w") / "single.npz"
    SingleLayerStudent(config="best", seed=0, total_steps=8000,
                       candidate_validation_episodes=5).fit(      # a short practice
        demonstrations(8000, seed=11)).save(p)
    return p


def test_evaluate_json_has_every_figure(tiny_weights, tmp_path, monkeypatch):
    monkeypatch.setenv("MIRRORBOT_CACHE", str(tmp_path))
    monkeypatch.setattr(E, "CEILING_TRAIN_STEPS", 5000)       # the real run uses >= 100k
    from mirrorbot_student.models import load_model
    r = E.evaluate(load_model(tiny_weights), episodes=4, seed=5)
    rec = r["recognition"]
    assert 0 <= rec["step_accuracy"] <= 1 and len(rec["confusion"]) == 3
    assert rec["ceiling_step_accuracy"] >= rec["step_accuracy"] - 0.1
    for w in WORDS:
        assert 0 <= r["performance"][w]["success_rate"] <= 1
        assert r["performance"][w]["teacher_success_rate"] >= 0.75
    assert 0 <= r["performance"]["action_agreement"] <= 1
    # network-only figures (controller memories off) beside the ones with the memories
    net = r["performance_network_only"]
    assert set(net) == set(r["performance"]) and set(net["go"]) == set(r["performance"]["go"])
    for w in WORDS:
        for p in (net, r["performance"]):
            assert 0 <= p[w]["success_without_collision_rate"] <= p[w]["success_rate"]
            assert p[w]["steps_ratio"] > 0
    assert net["action_agreement"] == r["performance"]["action_agreement"]
    assert r["mirror"]["overlap"] > r["mirror"]["mismatched_baseline"]
    # which of its five layers the 'best' learner kept, by its practice on its validation seed
    choice = r["candidate_choice"]
    assert choice["validation_seed"] == 100_000 and len(choice["success"]) == 5
    assert 0 <= choice["draw"] < 5 and "som_map_choice" not in r
    # the ceiling is cached: a second call reads the file
    assert list(tmp_path.glob("ceiling_*.json"))
    json.dumps(r)


def test_cli_train_and_evaluate(tmp_path):
    out = tmp_path / "w.npz"
    env_cache = {"MIRRORBOT_CACHE": str(tmp_path)}
    import os
    env = dict(os.environ, **env_cache)
    r = subprocess.run(
        [
            sys.executable, "-m", "mirrorbot_ros.cli", "train", "--model", "single", "--steps",
            "3000", "--seed", "1", "--out", str(out), "--set", "grid_shape=[8,12]"
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["steps"] == 3000 and out.exists()
    r = subprocess.run(
        [
            sys.executable, "-m", "mirrorbot_ros.cli", "evaluate", "--weights", str(out),
            "--episodes", "2", "--seed", "3", "--json", "--no-ceiling"
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    assert res["model"] == "single" and "confusion" in res["recognition"]
    assert res["inference_options"]["cycle_escape"] is False           # paper config
    r = subprocess.run(
        [
            sys.executable, "-m", "mirrorbot_ros.cli", "evaluate", "--weights", str(out),
            "--episodes", "1", "--seed", "3", "--json", "--no-ceiling", "--set",
            "cycle_escape=true", "--set", "winner_rule=reconstruction", "--set",
            "motor_readout=sample"
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["inference_options"] == {
        "no_turn_reversal": False, "cycle_escape": True, "winner_rule": "reconstruction",
        "motor_readout": "sample", "candidate_readout": "kept"}
    for bad_set, says in (("eta=0.5", "only inference-time"), ("cycle_escape=3", "true or false"),
                          ("som_mask_omitted=true", "has no option"),
                          ("motor_readout=softmax", "motor_readout")):
        r = subprocess.run([sys.executable, "-m", "mirrorbot_ros.cli", "evaluate", "--weights",
                            str(out), "--set", bad_set], capture_output=True, text=True, env=env,
                           timeout=120)
        assert r.returncode == 2 and says in r.stderr, (bad_set, r.stderr)
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"garbage")
    r = subprocess.run(
        [sys.executable, "-m", "mirrorbot_ros.cli", "evaluate", "--weights", str(bad)],
        capture_output=True, text=True, env=env, timeout=120
    )
    assert r.returncode == 2 and "bad.npz" in r.stderr


def test_sampled_readout_evaluation_repeats_and_draws(tiny_weights):
    """With ``motor_readout="sample"`` every episode draws from its own seeded stream: the
    same evaluation twice gives the same figures, and the draws are not the argmax."""
    from mirrorbot_student.codes import language_code, vision_code_world
    from mirrorbot_student.models import load_model
    m = E.apply_inference_options(load_model(tiny_weights), {"motor_readout": "sample"})
    demos = E.eval_stream(2, 5)
    Z, _ = encode_demos(demos)
    runs = [E.evaluate_performance_network_only(m, demos, Z, 3, 5) for _ in range(2)]
    assert runs[0] == runs[1]
    E.apply_inference_options(m, {"cycle_escape": False, "no_turn_reversal": False})
    lang = np.asarray(language_code("go"), np.float32)[None]
    poses = [(x, y, t) for x in (-0.6, 0.0, 0.6) for y in (-0.6, 0.0, 0.6) for t in (0, 2)]
    motors = [m.perform(np.asarray(vision_code_world(p), np.float32)[None], lang)[0]
              for p in poses]
    # two units to draw, each with a share of at least 5 % (300 draws miss one < 1e-6 times)
    i = next(i for i, mo in enumerate(motors)
             if (mo > 0).sum() >= 2 and (mo[mo > 0] / mo[mo > 0].sum()).min() >= 0.05)
    pol = E.student_policy(m, seed=(5, 0, 0))
    acts = {pol("go", poses[i]) for _ in range(300)}
    assert acts == set(np.nonzero(motors[i] > 0)[0].tolist())   # every positive unit, no other


def test_network_only_block_switches_the_memories_off(tiny_weights):
    from mirrorbot_student.models import load_model
    from mirrorbot_student.models import encode_demos
    m = load_model(tiny_weights)
    assert m.params["cycle_escape"] and m.params["no_turn_reversal"]          # best config
    demos = E.eval_stream(2, 5)
    Z, _ = encode_demos(demos)
    seen = []
    real = m.new_memory

    def spy(seed=None):
        mem = real(seed)
        seen.append((mem.cycle_escape, mem.no_turn_reversal))
        return mem
    m.new_memory = spy
    net = E.evaluate_performance_network_only(m, demos, Z, 2, 5)
    assert seen and all(s == (False, False) for s in seen)
    assert m.params["cycle_escape"] and m.params["no_turn_reversal"]          # restored
    # with the memories off already, the block is a copy of the given figures
    E.apply_inference_options(m, {"cycle_escape": False, "no_turn_reversal": False})
    seen.clear()
    again = E.evaluate_performance_network_only(m, demos, Z, 2, 5, with_memory=net)
    assert again == net and again is not net and not seen
