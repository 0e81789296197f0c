"""``mirrorbot play``'s pieces without DDS: the topics it plays, one pass, the bag clock."""
import sys
import types
from pathlib import Path

import pytest

from mirrorbot_ros import bagio, play_node

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))


class FakePub:
    def __init__(self):
        self.sent = []

    def publish(self, msg):
        self.sent.append(msg)


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    import make_demo_bag

    out = tmp_path_factory.mktemp("play") / "demo"
    make_demo_bag.main(["--steps", "40", "--out", str(out), "--level", "3"])
    return out


def _args(*argv):
    return play_node.build_parser().parse_args([str(a) for a in argv])


def test_played_topics_selects_names_the_missing_and_drops_the_recorded_clock(bag):
    info = bagio.bag_info(bag)
    assert set(play_node._played_topics(_args(bag), info)) == {t.name for t in info.topics}
    assert list(play_node._played_topics(_args(bag, "--topics", "/teacher/pose"), info)) == \
        ["/teacher/pose"]
    assert "/clock" not in play_node._played_topics(_args(bag, "--clock"), info)
    with pytest.raises(LookupError, match=r"no topic\(s\) \['/nope'\]; it has \["):
        play_node._played_topics(_args(bag, "--topics", "/teacher/pose", "/nope"), info)


def test_regex_and_excludes_choose_as_ros2_bag_play_does(bag):
    info = bagio.bag_info(bag)
    every = {t.name for t in info.topics}
    teacher = {n for n in every if n.startswith("/teacher/")}
    assert len(teacher) >= 3

    def played(*argv):
        return set(play_node._played_topics(_args(bag, *argv), info))
    assert played("--regex", "/teacher/.*") == teacher
    assert played("--regex", "/teacher/.*", "--topics", "/clock") == teacher | {"/clock"}
    assert played("--exclude-topics", "/clock") == every - {"/clock"}
    assert played("-x", "/teacher/.*") == every - teacher
    assert played("-e", "/teacher/.*", "-x", ".*/cmd_vel") == teacher - {"/teacher/cmd_vel"}
    # each expression must match the whole name (rosbag2's regex_match)
    assert played("-x", "pose") == every
    with pytest.raises(LookupError, match=r"no topic of .* is left to play"):
        play_node._played_topics(_args(bag, "-e", "/teacher"), info)
    with pytest.raises(LookupError, match=r"no topic\(s\) \['/nope'\]"):
        play_node._played_topics(_args(bag, "--exclude-topics", "/nope"), info)


@pytest.mark.parametrize("argv, why", [
    (["--regex", "("], "--regex '(' is not a regular expression"),
    (["--exclude-regex", "[a-"], "--exclude-regex '[a-' is not a regular expression"),
])
def test_a_bad_expression_is_refused_in_one_line(argv, why, bag, capsys):
    assert play_node.main([str(bag)] + argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and why in err[0], err


def test_one_pass_publishes_the_window_raw_and_in_order(bag):
    info = bagio.bag_info(bag)
    topics = ["/teacher/pose", "/teacher/cmd_vel"]
    pubs = {t: FakePub() for t in topics}
    stop = {"flag": False}
    window = (info.start_ns + 1_000_000_000, info.start_ns + 2_000_000_000)
    count = play_node._play_once(bag, pubs, window, None, 1000.0, stop)
    want = [(t, raw) for t, _, t_ns, raw in bagio.iter_raw(bag, set(topics), start_ns=window[0],
                                                           stop_ns=window[1])]
    assert count == len(want) > 10
    for t in topics:
        assert pubs[t].sent == [raw for name, raw in want if name == t]
    # a stop (SIGINT) publishes nothing more
    stop["flag"] = True
    assert play_node._play_once(bag, {t: FakePub() for t in topics}, window, None, 1.0,
                                stop) == 0


def test_bag_clock_carries_the_bag_time_at_its_rate(monkeypatch):
    node = types.SimpleNamespace(create_publisher=lambda *a: FakePub())
    clock = play_node._BagClock(node, 10.0, 2.0)  # 10 Hz, the bag played twice as fast
    clock.start(100.0, 5_000_000_000)
    assert clock.tick(100.0) == pytest.approx(100.1)   # due at once: bag time 5 s
    assert clock.tick(100.05) == pytest.approx(100.1)  # not due: nothing sent
    assert clock.tick(100.25) == pytest.approx(100.2)  # late: one tick, bag time 5.5 s
    sent = [m.clock.sec * 10**9 + m.clock.nanosec for m in clock.pub.sent]
    assert sent == [5_000_000_000, 5_500_000_000]
    monkeypatch.setattr(play_node.time, "monotonic", lambda: 100.3)
    clock.at_message(5_600_000_000)                    # a message's own time when due
    assert clock.pub.sent[-1].clock.sec == 5 and clock.pub.sent[-1].clock.nanosec == 600_000_000
    assert clock.next == pytest.approx(100.3)


def test_remap_rules_rename_played_topics_and_bad_ones_are_named(bag):
    info = bagio.bag_info(bag)
    args = _args(bag, "--remap", "/teacher/pose:=/s2/teacher/pose")
    play_node._check(args)
    names = play_node._published_names(args, play_node._played_topics(args, info))
    assert names["/teacher/pose"] == "/s2/teacher/pose"
    assert all(names[t] == t for t in names if t != "/teacher/pose")
    for rule, why in (("/teacher/pose", "expected FROM:=TO"),
                      ("/teacher/pose:=s2/pose", "'s2/pose' is not an absolute topic name"),
                      ("/a//b:=/c", "'/a//b' is not an absolute topic name")):
        with pytest.raises(ValueError, match=why):
            play_node._check(_args(bag, "--remap", rule))
    for rule, why in (("/nope:=/x", "/nope is not a played topic"),
                      ("/teacher/pose:=/teacher/cmd_vel", "two played topics would go out on "
                                                          r"\['/teacher/cmd_vel'\]")):
        args = _args(bag, "--remap", rule)
        with pytest.raises(LookupError, match=why):
            play_node._published_names(args, play_node._played_topics(args, info))
