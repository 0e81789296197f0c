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
    ("/**/student:\n  ros__parameters:\n    readout: all\n",
     "parameter readout='all' is not valid"),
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


def _blocked(tmp_path):
    """A path whose parent is a regular file: no user (root neither) can write there."""
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    return blocker / "out"


@pytest.mark.parametrize("args", [
    ["train", "--model", "single", "--steps", "2000", "--out", "{out}.npz"],
    ["train", "--model", "single", "--steps", "2000", "--seeds", "0-1", "--out",
     "{out}_{{seed}}.npz"],
    ["evaluate", "--weights", "bags/weights/single.npz", "--out", "{out}.json"],
    ["analyse", "--weights", "bags/weights/single.npz", "--out", "{out}.json"],
    ["figures", "--weights", "bags/weights/single.npz", "--out", "{out}"],
    ["train-pick", "--out", "{out}.npz"],
    ["experiment", "synonyms", "--steps", "1000", "--seeds", "0", "--out", "{out}"],
])
def test_an_output_that_cannot_be_written_is_refused_before_the_work(tmp_path, ros_env, args):
    """Training, evaluating or rendering for minutes must not end in a traceback at the save."""
    out = _blocked(tmp_path)
    res = _run([a.format(out=out) for a in args], ros_env)
    last = res.stderr.strip().splitlines()[-1]
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert "--out " in last and f": cannot write there ({out.parent} is a file, not a folder)" \
        in last, last
    assert not res.stdout.strip(), res.stdout      # nothing trained or evaluated


def test_a_directory_as_the_weight_file_is_refused_by_name(tmp_path, ros_env):
    res = _run(["train", "--model", "single", "--steps", "2000", "--out", str(tmp_path)],
               ros_env)
    last = res.stderr.strip().splitlines()[-1]
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert last.endswith(f"--out {tmp_path}: is a directory, expected a file name"), last


def test_train_checks_every_output_before_training_any(tmp_path, monkeypatch, capsys):
    from mirrorbot_student import train_command

    calls = []
    monkeypatch.setattr(train_command, "train_one", lambda **kw: calls.append(kw))
    (tmp_path / "1").write_text("seed 1's folder is a file")
    with pytest.raises(SystemExit) as exc:
        train_command.main(["--model", "single", "--steps", "10", "--seeds", "0-1",
                            "--out", f"{tmp_path}/{{seed}}/w.npz"])
    assert exc.value.code == 2 and calls == []      # seed 0's could be written: not trained
    assert f"--out {tmp_path}/1/w.npz: cannot write there" in capsys.readouterr().err
    train_command.main(["--model", "single", "--steps", "10", "--out", str(tmp_path / "0/w.npz")])
    assert [c["out"] for c in calls] == [str(tmp_path / "0/w.npz")]
    assert list((tmp_path / "0").iterdir()) == []   # the check leaves no file behind


def test_record_into_a_place_it_cannot_write_is_one_line(tmp_path, ros_env):
    res = _run(["record", "--out", str(_blocked(tmp_path)), "--duration", "1"], ros_env)
    lines = [x for x in res.stderr.splitlines() if x.strip()]
    assert res.returncode == 1 and len(lines) == 1, res.stderr
    assert lines[0].startswith("mirrorbot record: ") and "cannot write a bag there" in lines[0]


def test_an_os_error_of_any_command_is_one_line(monkeypatch, capsys):
    """The dispatcher's net: a full disk or a vanished file never shows a traceback."""
    import types

    from mirrorbot_ros import cli

    def fail(argv):
        raise OSError(28, "No space left on device", "/data/w.npz")

    monkeypatch.setitem(sys.modules, "fake_command", types.SimpleNamespace(main=fail))
    monkeypatch.setitem(cli.COMMANDS, "fake", ("fake_command", "a test command"))
    assert cli.main(["fake"]) == 1
    assert capsys.readouterr().err == "mirrorbot fake: No space left on device: /data/w.npz\n"


def test_a_student_out_it_cannot_write_is_refused_at_start_up(tmp_path, ros_env):
    out = _blocked(tmp_path) / "w.npz"
    line = _one_line(_run(["student", "--ros-args", "-p", f"out:={out}"], ros_env))
    assert line == (f"mirrorbot student: parameter out {out}: cannot write there "
                    f"({out.parent.parent} is a file, not a folder)"), line


def test_check_output_tries_the_file_name_itself(tmp_path):
    """A name the file system refuses (too long) fails at the check, not at the save."""
    from mirrorbot_sim.constraints import check_output

    with pytest.raises(ValueError, match=r": cannot write there \(File name too long\)$"):
        check_output(tmp_path / ("x" * 300 + ".npz"))
    ok = tmp_path / "w.npz"
    assert check_output(ok) == str(ok)
    assert list(tmp_path.iterdir()) == []        # nothing left behind, the name not taken


@pytest.mark.parametrize("node,param,expect", [
    ("sim", "rate_hz:=1e308",
     "parameter rate_hz=1e+308 is not valid: expected a number <= 1000.0"),
    ("language", "reset_timeout:=1e308",
     "parameter reset_timeout=1e+308 is not valid: expected a number <= 3600.0"),
    ("student", "activations_hz:=.nan", "parameter activations_hz=nan is not valid: expected a "
     "finite number"),
])
def test_a_rate_or_duration_beyond_what_a_timer_takes_is_one_line(ros_env, node, param, expect):
    line = _one_line(_run([node, "--ros-args", "-p", param], ros_env))
    assert line == f"mirrorbot {node}: {expect}", line
