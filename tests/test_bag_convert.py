"""``mirrorbot bag-convert -i IN ... -o OPTIONS.yaml`` (rosbag2's convert) without DDS: merging,
choosing topics, a time window, splitting, several outputs in one pass, and the refusals."""
import subprocess
import sys

import numpy as np
import pytest
import yaml

from mirrorbot_ros import bag_convert, bagio
from tests.test_bags import make_bag


@pytest.fixture(scope="module")
def two_bags(tmp_path_factory):
    base = tmp_path_factory.mktemp("convert")
    return make_bag(base / "a", 300, seed=1), make_bag(base / "b", 200, seed=2)


def _options(tmp_path, *bags):
    path = tmp_path / "out.yaml"
    path.write_text(yaml.safe_dump({"output_bags": list(bags)}))
    return path


def _run(argv):
    return subprocess.run([sys.executable, "-m", "mirrorbot_ros.cli", "bag-convert", *argv],
                          capture_output=True, text=True, timeout=120)


def test_two_bags_merge_in_log_time_order_byte_for_byte(two_bags, tmp_path):
    a, b = two_bags
    opts = _options(tmp_path, {"uri": str(tmp_path / "merged"), "storage_id": "mcap",
                               "all_topics": True})
    r = _run(["-i", str(a), "-i", str(b), "mcap", "-o", str(opts)])
    assert r.returncode == 0, r.stderr
    assert f"wrote {bagio.bag_info(a).message_count + bagio.bag_info(b).message_count}" \
        in r.stdout
    got = list(bagio.iter_raw(tmp_path / "merged"))
    want = sorted([*bagio.iter_raw(a), *bagio.iter_raw(b)], key=lambda m: m[2])  # stable: a
    assert got == want
    merged = {t.name: t for t in bagio.bag_info(tmp_path / "merged").topics}
    for t in bagio.bag_info(a).topics:           # each topic with its recorded QoS and type
        assert (merged[t.name].type, merged[t.name].qos) == (t.type, t.qos)


def test_topics_a_window_and_splitting_in_one_pass(two_bags, tmp_path):
    a, _ = two_bags
    info = bagio.bag_info(a)
    lo, hi = info.start_ns + 5_000_000_000, info.start_ns + 20_000_000_000
    steps = {"uri": str(tmp_path / "steps"), "topics": ["/teacher/pose", "/teacher/cmd_vel"],
             "regex": "/teacher/behaviour.*", "exclude_topics": ["/teacher/behaviour_done"],
             "start_time_ns": lo, "end_time_ns": hi}
    split = {"uri": str(tmp_path / "split"), "all_topics": True, "exclude_regex": "/arena/.*",
             "topic_types": ["std_msgs/msg/String"], "max_bagfile_duration": 10,
             "use_sim_time": True}                       # a live-only key: ignored
    written = bag_convert.convert([a], bag_convert.load_options(_options(tmp_path, steps,
                                                                         split)))
    assert list(written) == [str(tmp_path / "steps"), str(tmp_path / "split")]
    got = list(bagio.iter_raw(tmp_path / "steps"))
    assert {m[0] for m in got} == {"/teacher/pose", "/teacher/cmd_vel", "/teacher/behaviour"}
    assert all(lo <= m[2] <= hi for m in got)
    assert got == [m for m in bagio.iter_raw(a, {m[0] for m in got}) if lo <= m[2] <= hi]
    assert written[str(tmp_path / "steps")] == len(got)
    # the window's steps train as the source bag's steps in it
    d, whole = bagio.load_demonstrations(tmp_path / "steps"), bagio.load_demonstrations(a)
    assert len(d["action"]) > 100
    assert np.array_equal(d["action"], whole["action"][np.isin(whole["stamp_ns"],
                                                               d["stamp_ns"])])
    # the second output: every topic but /arena/*, split into files of 10 s
    split_info = bagio.bag_info(tmp_path / "split")
    assert len(split_info.files) >= 3
    assert {t.name for t in split_info.topics} == \
        {t.name for t in info.topics if not t.name.startswith("/arena/")}
    assert list(bagio.iter_raw(tmp_path / "split")) == \
        [m for m in bagio.iter_raw(a) if not m[0].startswith("/arena/")]


def test_the_chooser_is_rosbag2s(two_bags):
    choose = bagio.topic_chooser(topics=["/a"], regex="/s[0-9]/.*",
                                 types=["std_msgs/msg/String"], exclude_topics=["/s1/x"],
                                 exclude_regex=".*/hidden", exclude_types=["x/msg/Y"])
    assert choose("/a", "t/msg/T") and choose("/s2/pose", "t/msg/T")
    assert choose("/word", "std_msgs/msg/String")
    assert not choose("/b", "t/msg/T") and not choose("/s1/x", "t/msg/T")
    assert not choose("/s2/hidden", "t/msg/T") and not choose("/a", "x/msg/Y")
    assert not choose("/x/s2/pose", "t/msg/T")            # the whole name must match
    assert bagio.topic_chooser(all_topics=True)("/anything", "t/msg/T")


BAD = [
    ({"all_topics": True}, "output_bags[0]: uri: expected the output bag's directory"),
    ({"uri": "x", "storage_id": "sqlite3", "all_topics": True}, "only 'mcap' is written"),
    ({"uri": "x"}, "no topic chosen: set all_topics, topics, topic_types or regex"),
    ({"uri": "x", "topics": "/a"}, "topics: expected a list of names"),
    ({"uri": "x", "regex": "(", "all_topics": True}, "output_bags[0]: "),
    ({"uri": "x", "all_topics": True, "max_bagfile_size": -1}, "max_bagfile_size: expected"),
    ({"uri": "x", "all_topics": True, "start_time_ns": "soon"}, "start_time_ns: expected"),
    ({"uri": "x", "all_topics": True, "services": ["/s"]}, "'services' is not supported here"),
    ({"uri": "x", "all_topics": True, "storage_preset_profile": "huge"},
     "storage_preset_profile 'huge': expected one of"),
]


@pytest.mark.parametrize("opts, why", BAD)
def test_bad_options_are_refused_in_one_line(opts, why, two_bags, tmp_path):
    r = _run(["-i", str(two_bags[0]), "-o", str(_options(tmp_path, opts))])
    err = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(err) == 1 and why in err[0], r.stderr
    assert err[0].startswith("mirrorbot bag-convert: -o ")
    assert not (tmp_path / "x").exists()


def test_bad_inputs_and_files_are_refused_and_no_bag_is_left(two_bags, tmp_path):
    a, _ = two_bags
    opts = _options(tmp_path, {"uri": str(tmp_path / "one"), "all_topics": True},
                    {"uri": str(tmp_path / "two"), "all_topics": True})
    r = _run(["-i", str(tmp_path / "nope"), "-o", str(opts)])
    assert r.returncode == 1 and "nope: no such bag directory" in r.stderr, r.stderr
    r = _run(["-i", str(a), "sqlite3", "-o", str(opts)])
    assert r.returncode == 2 and "only 'mcap' bags are read here" in r.stderr
    (tmp_path / "two").mkdir()                 # the second output exists: neither is written
    r = _run(["-i", str(a), "-o", str(opts)])
    assert r.returncode == 1 and "two: exists already" in r.stderr, r.stderr
    assert not (tmp_path / "one").exists() and not (tmp_path / "one.partial").exists()
    for text, why in [("output_bags: []", "expected 'output_bags:'"), ("{[", "not YAML"),
                      (f"output_bags: [{{uri: {tmp_path}/d, all_topics: true}}, "
                       f"{{uri: {tmp_path}/d, all_topics: true}}]", "two output bags have")]:
        (tmp_path / "bad.yaml").write_text(text)
        r = _run(["-i", str(a), "-o", str(tmp_path / "bad.yaml")])
        assert r.returncode == 2 and why in r.stderr and "Traceback" not in r.stderr, r.stderr
