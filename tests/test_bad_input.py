"""Bad input at start-up gets one clear line naming what was wrong and what was expected."""
import subprocess
import sys

import pytest

CLI = [sys.executable, "-m", "mirrorbot_ros.cli"]


def _run(args, env, timeout=60):
    return subprocess.run(CLI + args, capture_output=True, text=True, timeout=timeout, env=env)


def _one_line(res):
    lines = [x for x in res.stderr.splitlines() if x.strip()]
    assert res.returncode == 2, (res.returncode, res.stderr)
    assert "Traceback" not in res.stderr, res.stderr
    assert len(lines) == 1, lines
    return lines[0]


@pytest.mark.parametrize("text,expect", [
    ("/**/student:\n  ros__parameters:\n    mode: [unclosed\n", "Couldn't parse params file"),
    ("/**/student:\n  ros__parameters:\n    save_every: \"abc\"\n",
     "parameter save_every has the wrong type: expected int"),
    ("/**/student:\n  ros__parameters:\n    mode: dance\n", "parameter mode='dance' is not valid"),
    ("/**/student:\n  ros__parameters:\n    buffer: 0\n", "parameter buffer=0 is not valid"),
    ("/**/student:\n  ros__parameters:\n    motor_readout: softmax\n",
     "parameter motor_readout='softmax' is not valid"),
    ("/**/student:\n  ros__parameters:\n    network_only: \"yes\"\n",
     "parameter network_only has the wrong type: expected bool"),
    ("/**/student:\n  ros__parameters:\n    winner_rule: cosine\n",
     "parameter winner_rule='cosine' is not valid: expected one of"),
    ("/**/student:\n  ros__parameters:\n    model: hierarchical\n    winner_rule: dot\n",
     "parameter winner_rule='dot' is not valid for the hierarchical model"),
])
def test_a_bad_params_file_is_one_line(tmp_path, ros_env, text, expect):
    f = tmp_path / "params.yaml"
    f.write_text(text)
    line = _one_line(_run(["student", "--ros-args", "--params-file", str(f)], ros_env))
    assert line.startswith("mirrorbot student: ") and expect in line, line


@pytest.mark.parametrize("node", ["sim", "language", "student"])
def test_a_negative_seed_parameter_is_one_line(ros_env, node):
    line = _one_line(_run([node, "--ros-args", "-p", "seed:=-1"], ros_env))
    assert line == f"mirrorbot {node}: parameter seed=-1 is not valid: expected a number >= 0"


def test_a_missing_params_file_is_one_line(tmp_path, ros_env):
    line = _one_line(_run(["sim", "--ros-args", "--params-file", str(tmp_path / "no.yaml")],
                          ros_env))
    assert "Error opening YAML file" in line and "--params-file FILE" in line, line


def test_random_bytes_as_weights_say_it_is_not_a_weight_file(tmp_path, ros_env):
    f = tmp_path / "random.npz"
    f.write_bytes(bytes(range(256)) * 40)
    for args in (["student", "--ros-args", "-p", f"weights:={f}"],
                 ["evaluate", "--weights", str(f)]):
        line = _one_line(_run(args, ros_env, timeout=120))
        assert line.endswith(f"{f}: not a MirrorBot weight file (not an .npz archive)"), line
        assert "pickle" not in line


@pytest.mark.parametrize("node,value,expect", [
    ("teacher", "go=go,xyzzyq", "word 'xyzzyq' of 'go' is uncodable"),
    ("language", "pick=pick,pick", "vocabulary"),
    ("student", "/nonexistent/vocab.yaml", "vocabulary file /nonexistent/vocab.yaml"),
])
def test_a_bad_vocabulary_is_refused_at_start_up_in_one_line(ros_env, node, value, expect):
    line = _one_line(_run([node, "--ros-args", "-p", f"vocabulary:={value}"], ros_env))
    assert line.startswith(f"mirrorbot {node}: parameter vocabulary: ") and expect in line, line


@pytest.mark.parametrize("args", [
    ["evaluate", "--weights", "bags/weights/single.npz", "--seed", "-1"],
    ["analyse", "--weights", "bags/weights/single.npz", "--seed", "-1"],
    ["figures", "--weights", "bags/weights/single.npz", "--seed", "-1"],
    ["train", "--model", "single", "--eval-seed", "-1"],
    ["train", "--model", "single", "--seed", "x"],
    ["teacher-eval", "--seed", "-1"],
    ["train-pick", "--seed", "-1"],
])
def test_a_negative_seed_is_refused_by_name(ros_env, args):
    """NumPy takes no negative seed: the command says so instead of a generator's traceback."""
    res = _run(args, ros_env)
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    last = res.stderr.strip().splitlines()[-1]
    assert "seed: expected a non-negative integer seed, got" in last, last


def test_say_network_only_without_action_is_one_line(ros_env):
    line = _one_line(_run(["say", "go", "--network-only"], ros_env))
    assert line.startswith("mirrorbot say: --network-only needs --action"), line
