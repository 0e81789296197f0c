"""``--qos-profile-overrides-path`` (rosbag2's file) of ``mirrorbot record`` and ``play``,
without DDS: the policies read, merged onto the tool's own choice, and the refusals."""
from pathlib import Path

import pytest

from mirrorbot_ros import play_node, qos_overrides, record_node

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / "bags" / "teacher_demo"


def _file(tmp_path, text):
    path = tmp_path / "overrides.yaml"
    path.write_text(text)
    return path


def test_the_file_sets_the_policies_it_names_and_keeps_the_others(tmp_path):
    from rclpy.duration import Duration
    from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                           ReliabilityPolicy)

    path = _file(tmp_path, "/teacher/pose:\n  reliability: best_effort\n  depth: 5\n"
                           "  deadline: {sec: 1, nsec: 500}\n"
                           "/s2/cmd_vel: {durability: transient_local, liveliness: automatic}\n")
    overrides = qos_overrides.load(path)
    assert set(overrides) == {"/teacher/pose", "/s2/cmd_vel"}
    base = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL,
                      history=HistoryPolicy.KEEP_LAST, depth=1000,
                      lifespan=Duration(seconds=3))
    pose = qos_overrides.apply(base, overrides["/teacher/pose"])
    assert pose.reliability == ReliabilityPolicy.BEST_EFFORT and pose.depth == 5
    assert pose.deadline == Duration(seconds=1, nanoseconds=500)
    # what the file leaves out is the tool's choice
    assert pose.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert pose.history == HistoryPolicy.KEEP_LAST and pose.lifespan == Duration(seconds=3)
    cmd = qos_overrides.apply(base, overrides["/s2/cmd_vel"])
    assert cmd.liveliness == LivelinessPolicy.AUTOMATIC and cmd.depth == 1000
    assert qos_overrides.apply(base, {}) is base
    assert qos_overrides.load(None) == {}
    assert qos_overrides.describe(overrides["/teacher/pose"]) == \
        "reliability best_effort, depth 5, deadline 1 s"


BAD = [
    ("/a: {reliability: bogus}", "/a: reliability: 'bogus': expected one of"),
    ("a/b: {depth: 1}", "'a/b' is not an absolute topic name"),
    ("/a: {depth: -1}", "/a: depth: -1: expected an integer >= 0"),
    ("/a: {depth: 2.5}", "/a: depth: 2.5: expected an integer >= 0"),
    ("/a: {deadline: {sec: 1}}", "/a: deadline: {'sec': 1}: expected {sec: S, nsec: N}"),
    ("/a: {colour: red}", "/a: colour: unexpected key (expected history,"),
    ("/a: {avoid_ros_namespace_conventions: 1}", "expected true or false"),
    ("/a: 3", "/a: expected a mapping of QoS policies, got 3"),
    ("- /a\n- /b\n", "expected a mapping of topic names to QoS policies"),
    ("", "expected a mapping of topic names to QoS policies"),
    ("/a: {depth: [1\n", "not YAML"),
]


@pytest.mark.parametrize("text, why", BAD)
def test_a_bad_file_is_refused_in_one_line(text, why, tmp_path):
    path = _file(tmp_path, text)
    with pytest.raises(ValueError) as err:
        qos_overrides.load(path)
    msg = str(err.value)
    assert msg.startswith(f"--qos-profile-overrides-path {path}: ")
    assert why in msg and "\n" not in msg, msg


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(ValueError, match="cannot read it"):
        qos_overrides.load(tmp_path / "none.yaml")


@pytest.mark.parametrize("command", ["record", "play"])
def test_both_commands_refuse_a_bad_file_before_they_start(command, tmp_path, capsys):
    path = _file(tmp_path, "/teacher/pose: {reliability: sometimes}\n")
    out = tmp_path / "bag"
    argv = ["--qos-profile-overrides-path", str(path)]
    if command == "record":
        code = record_node.main(["--out", str(out)] + argv)
    else:
        code = play_node.main([str(BAG)] + argv)
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "reliability: 'sometimes': expected one of" in err[0], err
    assert err[0].startswith(f"mirrorbot {command}: --qos-profile-overrides-path")
    assert not out.exists() and not (tmp_path / "bag.partial").exists()
