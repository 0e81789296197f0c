"""Bags split into several files (``BagWriter(max_seconds=..., max_bytes=...)``, ``mirrorbot
record --max-bag-duration / --max-bag-size``, as rosbag2 splits), without DDS: metadata, every
reader, training, the repair of a split recording cut short, the refusals."""
import numpy as np
import pytest

from mirrorbot_ros import bagio, record_node
from tests.test_bags import _check_jazzy_bag, make_bag, meta_of as _meta


@pytest.fixture(scope="module")
def one_file(tmp_path_factory):
    return make_bag(tmp_path_factory.mktemp("split") / "demo", 600, seed=4, chunk_kib=16)


def _copy(src, out, **split):
    """``src`` written again by a BagWriter with ``split`` (the same topics, order, bytes)."""
    info = bagio.bag_info(src)
    with bagio.BagWriter(out, chunk_bytes=16 << 10, **split) as w:
        for t in info.topics:
            w.add_topic(t.name, t.type, t.qos)
        for topic, _, t_ns, raw in bagio.iter_raw(src):
            w.write(topic, t_ns, raw)
    return out


def test_a_bag_split_by_duration_holds_every_message_in_files_of_that_span(one_file, tmp_path):
    split = _copy(one_file, tmp_path / "by_time", max_seconds=10)
    m, whole = _meta(split), _meta(one_file)
    n = len(m["relative_file_paths"])
    assert n >= 3 and m["relative_file_paths"] == [f"by_time_{k}.mcap" for k in range(n)]
    assert [f["path"] for f in m["files"]] == m["relative_file_paths"]
    # each file spans less than 10 s of log time; the next starts 10 s or more after it did
    starts = [f["starting_time"]["nanoseconds_since_epoch"] for f in m["files"]]
    assert all(f["duration"]["nanoseconds"] < 10e9 for f in m["files"])
    assert all(b - a >= 10e9 for a, b in zip(starts, starts[1:]))
    # the bag as a whole is the one-file bag: span, counts per topic, the messages in order
    for key in ("starting_time", "duration", "message_count"):
        assert m[key] == whole[key], key
    assert sum(f["message_count"] for f in m["files"]) == whole["message_count"]
    assert m["topics_with_message_count"] == whole["topics_with_message_count"]
    assert list(bagio.iter_raw(split)) == list(bagio.iter_raw(one_file))
    # each file is complete in itself (its own schemas, channels, summary) and rosbag2's
    _check_files_alone(split, m)
    _check_jazzy_keys(split)
    # bag-info lists the files one per line, as ros2 bag info does
    lines = bagio.format_info(bagio.bag_info(split)).splitlines()
    assert lines[:n] == [f"{'Files:' if k == 0 else '':19}by_time_{k}.mcap" for k in range(n)]


def _check_files_alone(bag, m):
    from mcap.reader import make_reader

    total = 0
    for rel, entry in zip(m["relative_file_paths"], m["files"]):
        with open(bag / rel, "rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            assert {c.topic for c in summary.channels.values()} == \
                {t["topic_metadata"]["name"] for t in m["topics_with_message_count"]}
            assert summary.statistics.message_count == entry["message_count"]
            total += sum(1 for _ in reader.iter_messages())
    assert total == m["message_count"]


def _check_jazzy_keys(bag):
    """The one-file check of tests/test_bags.py, but for the files list."""
    text = (bag / "metadata.yaml").read_text()
    assert text.startswith("rosbag2_bagfile_information:\n  version: 9\n"
                           "  storage_identifier: mcap\n")
    m = _meta(bag)
    assert m["ros_distro"] == "jazzy"
    for f in m["files"]:
        assert list(f) == ["path", "starting_time", "duration", "message_count"]


def test_a_bag_split_by_size_trains_as_the_one_file_bag(one_file, tmp_path):
    limit = 40 << 10
    split = _copy(one_file, tmp_path / "by_size", max_bytes=limit)
    m = _meta(split)
    assert len(m["files"]) >= 3
    sizes = [(split / rel).stat().st_size for rel in m["relative_file_paths"]]
    assert all(s >= limit for s in sizes[:-1]), sizes     # each full when the next began
    a, b = bagio.load_demonstrations(split), bagio.load_demonstrations(one_file)
    assert a.keys() == b.keys()
    for key in a:
        assert np.array_equal(a[key], b[key]), key
    info = bagio.bag_info(split)
    assert info.files == [split / rel for rel in m["relative_file_paths"]]
    assert info.size == sum(sizes)


def test_no_split_is_the_one_file_bag_as_before(one_file, tmp_path):
    same = _copy(one_file, tmp_path / "same", max_seconds=0, max_bytes=None)
    assert _meta(same)["relative_file_paths"] == ["same_0.mcap"]
    _check_jazzy_bag(same)
    assert sorted(p.name for p in same.iterdir()) == ["metadata.yaml", "same_0.mcap"]


def test_a_split_recording_cut_short_is_repaired_whole(one_file, tmp_path):
    """A recorder killed mid-file: the files before are complete, the open one has its
    flushed chunks; the repair keeps them all, as one file."""
    info = bagio.bag_info(one_file)
    w = bagio.BagWriter(tmp_path / "live", chunk_bytes=4096, max_seconds=10).open()
    for t in info.topics:
        w.add_topic(t.name, t.type, t.qos)
    sent = list(bagio.iter_raw(one_file))
    for topic, _, t_ns, raw in sent:
        w.write(topic, t_ns, raw)
    # No close(): a SIGKILL. The partial bag has no metadata.yaml, so it is no bag yet.
    partial = tmp_path / "live.partial"
    assert len(list(partial.glob("live_*.mcap"))) >= 3
    with pytest.raises(bagio.BagError, match="metadata.yaml: missing; the recording was cut"):
        bagio.bag_info(partial)
    channels, msgs, truncated = bagio.salvage(partial)
    assert truncated and 0.9 * len(sent) <= len(msgs) < len(sent)
    out, n, _ = bagio.repair(partial)
    assert out == tmp_path / "live" and n == len(msgs) and not partial.exists()
    got = list(bagio.iter_raw(out))
    assert got == sent[:n]              # the messages up to the cut, in order
    w.abort()


def test_split_files_sort_by_their_index():
    from pathlib import Path

    names = ["b_10.mcap", "b_2.mcap", "b_0.mcap", "b_1.mcap"]
    assert [p.name for p in sorted(map(Path, names), key=bagio._split_key)] == \
        ["b_0.mcap", "b_1.mcap", "b_2.mcap", "b_10.mcap"]


@pytest.mark.parametrize("argv, why", [
    (["--max-bag-size", "-5"], "--max-bag-size must be >= 0 (0: no splitting), got -5"),
    (["--max-bag-duration", "-1"], "--max-bag-duration must be >= 0 (0: no splitting)"),
    (["-d", "nan"], "--max-bag-duration must be >= 0"),
])
def test_bad_split_limits_are_refused_in_one_line(argv, why, tmp_path, capsys):
    assert record_node.main(["--out", str(tmp_path / "bag")] + argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and why in err[0], err
    assert not (tmp_path / "bag").exists() and not (tmp_path / "bag.partial").exists()


def test_the_writer_refuses_a_negative_limit(tmp_path):
    with pytest.raises(ValueError, match="max_seconds must be >= 0"):
        bagio.BagWriter(tmp_path / "x", max_seconds=-1)
