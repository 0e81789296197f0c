"""Bags without ROS processes: format, the shipped bag read by an independent reader,
demonstrations from a bag, repair of a cut-short bag, clear errors, online == offline."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from mirrorbot_ros import bagio, contract

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "bags" / "teacher_demo"
sys.path.insert(0, str(ROOT / "scripts"))


def make_bag(out, steps, seed=0, **kw):
    import make_demo_bag

    args = ["--steps", str(steps), "--seed", str(seed), "--out", str(out), "--level", "3"]
    for k, v in kw.items():
        args += [f"--{k.replace('_', '-')}", str(v)]
    assert make_demo_bag.main(args) == 0
    return Path(out)


@pytest.fixture(scope="module")
def small_bag(tmp_path_factory):
    return make_bag(tmp_path_factory.mktemp("bags") / "demo", 1500, seed=3, chunk_kib=64)


def meta_of(bag):
    return yaml.safe_load((Path(bag) / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


# ------------------------------------------------------------------------ format
def test_metadata_is_rosbag2_jazzy_v9_mcap(small_bag):
    m = meta_of(small_bag)
    assert m["version"] == 9
    assert m["storage_identifier"] == "mcap"
    assert m["relative_file_paths"] == ["demo_0.mcap"]
    assert (small_bag / "demo_0.mcap").is_file()
    assert not (small_bag.parent / "demo.partial").exists()
    topics = {t["topic_metadata"]["name"]: t for t in m["topics_with_message_count"]}
    assert set(topics) == set(bagio.TEACHER_TOPICS)
    assert m["message_count"] == sum(t["message_count"] for t in topics.values())
    for name, msgtype in bagio.TEACHER_TOPICS.items():
        spec = contract.qos_of(name)
        rel, dur, depth = spec.reliability, spec.durability, spec.depth
        tm = topics[name]["topic_metadata"]
        assert tm["type"] == msgtype and tm["serialization_format"] == "cdr"
        assert tm["type_description_hash"].startswith("RIHS01_")
        (qos,) = tm["offered_qos_profiles"]  # Jazzy v9: a YAML list of profiles
        assert (qos["reliability"], qos["durability"], qos["depth"]) == (rel, dur, depth)
        assert qos["history"] == "keep_last"
    # One step = pose + cmd_vel + marker + clock.
    for name in ("/teacher/pose", "/teacher/cmd_vel", "/teacher/behaviour", "/clock"):
        assert topics[name]["message_count"] == 1500
    info = bagio.bag_info(small_bag)
    assert info.compression.startswith("zstd")
    assert info.duration_ns == 1499 * 100_000_000 + 5  # last step's marker: t_k + 5 ns


def test_bag_info_command_lists_topics(small_bag):
    out = subprocess.run([sys.executable, "-m", "mirrorbot_ros.cli", "bag-info", str(small_bag)],
                         capture_output=True, text=True, check=True).stdout
    assert "Storage id:        mcap" in out and "Compression:       zstd" in out
    for name, msgtype in bagio.TEACHER_TOPICS.items():
        line = next(x for x in out.splitlines() if f"Topic: {name} " in x)
        assert msgtype in line
    assert "| Count:     1500 |" in next(x for x in out.splitlines() if "/teacher/pose " in x)


def test_bag_steps_are_the_sequencer_demonstrations(small_bag):
    from mirrorbot_teacher.sequencer import demonstrations

    d = bagio.load_demonstrations(small_bag)
    ref = demonstrations(1500, seed=3)
    for key in ("action", "word", "episode", "t", "teacher", "motor_changed"):
        assert np.array_equal(d[key], ref[key]), key
    np.testing.assert_allclose(d["pose"], ref["pose"], atol=1e-12)
    assert np.array_equal(d["stamp_ns"], np.arange(1500) * 100_000_000)


# ------------------------------------------------------- independent reader (mcap)
def _independent_check(bag, decode_per_topic):
    """Read with the mcap library + mcap_ros2 decoder (not rosbags, not our code)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    m = meta_of(bag)
    want = {t["topic_metadata"]["name"]: (t["topic_metadata"]["type"], t["message_count"])
            for t in m["topics_with_message_count"]}
    (rel,) = m["relative_file_paths"]
    counts, decoded = {}, {}
    with open(bag / rel, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        assert header.profile == "ros2"
        summary = reader.get_summary()
        for ch in summary.channels.values():
            sch = summary.schemas[ch.schema_id]
            assert ch.message_encoding == "cdr"
            assert sch.encoding == "ros2msg"
            assert sch.name == want[ch.topic][0]
            assert "offered_qos_profiles" in ch.metadata
        for sch, ch, msg in reader.iter_messages():  # noqa: B007
            counts[ch.topic] = counts.get(ch.topic, 0) + 1
        f.seek(0)
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for topic in want:
            decoded[topic] = []
        for sch, ch, msg, ros in reader.iter_decoded_messages():  # noqa: B007
            lst = decoded[ch.topic]
            if len(lst) < decode_per_topic:
                lst.append((msg.log_time, ros))
            if all(len(v) >= min(decode_per_topic, want[t][1]) for t, v in decoded.items()):
                break
    assert counts == {t: n for t, (_, n) in want.items()}
    assert sum(counts.values()) == m["message_count"]
    return decoded


def test_independent_reader_small_bag(small_bag):
    from mirrorbot_teacher.behaviours import WORDS

    dec = _independent_check(small_bag, 50)
    poses = dec["/teacher/pose"]
    for k, (log_time, msg) in enumerate(poses):
        assert msg.header.frame_id == "arena"
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == k * 100_000_000
        assert log_time == k * 100_000_000
    for (_, cmd), (_, pose), (_, mk) in zip(dec["/teacher/cmd_vel"], poses,
                                            dec["/teacher/behaviour"]):
        st = [(m.header.stamp.sec, m.header.stamp.nanosec) for m in (cmd, pose, mk)]
        assert st[0] == st[1] == st[2]
        assert mk.text in WORDS and mk.type == 9  # TEXT_VIEW_FACING
    assert dec["/teacher/word"][0][1].data == "go"


@pytest.mark.skipif(not SHIPPED.is_dir(), reason="bags/teacher_demo not generated")
def test_independent_reader_shipped_bag():
    size = sum(f.stat().st_size for f in SHIPPED.iterdir())
    assert size < 20 * 2**20
    dec = _independent_check(SHIPPED, 20)
    assert {m.text for _, m in dec["/teacher/behaviour"]} <= {"go", "pick", "lift"}
    assert meta_of(SHIPPED)["topics_with_message_count"]


# ------------------------------------------------- as Jazzy's rosbag2 writes it
#: Key order of rosbag2's metadata encoder (rosbag2_storage/yaml.hpp, Jazzy).
JAZZY_KEYS = ["version", "storage_identifier", "duration", "starting_time", "message_count",
              "topics_with_message_count", "compression_format", "compression_mode",
              "relative_file_paths", "files", "custom_data", "ros_distro"]
JAZZY_QOS_KEYS = ["history", "depth", "reliability", "durability", "deadline", "lifespan",
                  "liveliness", "liveliness_lease_duration", "avoid_ros_namespace_conventions"]


def _package_hash(msgtype):
    """The RIHS01 hash the installed ROS wheel ships (share/<pkg>/msg/<Type>.json)."""
    import json

    pkg, kind, name = msgtype.split("/")
    doc = json.loads((Path(sys.prefix) / "share" / pkg / kind / f"{name}.json").read_text())
    (h,) = [t["hash_string"] for t in doc["type_hashes"] if t["type_name"] == msgtype]
    return h


def _check_jazzy_bag(bag):
    """metadata.yaml, the MCAP 'rosbag2' record, channel metadata, schemas and times as Jazzy's
    rosbag2 (mcap_storage.cpp, yaml.hpp, qos.cpp) writes them, read by rosbags and by mcap."""
    import re

    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Reader

    text = (bag / "metadata.yaml").read_text()
    assert text.startswith("rosbag2_bagfile_information:\n  version: 9\n"
                           "  storage_identifier: mcap\n")
    m = meta_of(bag)
    assert list(m) == JAZZY_KEYS
    assert m["version"] == 9 and m["ros_distro"] == "jazzy" and m["custom_data"] is None
    assert m["compression_mode"] == "" and m["compression_format"] == ""
    (f,) = m["files"]
    assert list(f) == ["path", "starting_time", "duration", "message_count"]
    assert [f["path"]] == m["relative_file_paths"]
    assert (f["starting_time"], f["duration"], f["message_count"]) == (
        m["starting_time"], m["duration"], m["message_count"])
    topics = {t["topic_metadata"]["name"]: t["topic_metadata"]
              for t in m["topics_with_message_count"]}
    start = m["starting_time"]["nanoseconds_since_epoch"]
    end = start + m["duration"]["nanoseconds"]

    with open(bag / f["path"], "rb") as fh:
        reader = make_reader(fh)
        assert reader.get_header().profile == "ros2"
        # The 'rosbag2' metadata record: serialized_metadata is metadata.yaml's mapping.
        (rec,) = [r for r in reader.iter_metadata() if r.name == "rosbag2"]
        assert list(rec.metadata) == ["serialized_metadata"]
        assert yaml.safe_load(rec.metadata["serialized_metadata"]) == m
        summary = reader.get_summary()
        assert summary.statistics.metadata_count == 1
        assert (summary.statistics.message_start_time,
                summary.statistics.message_end_time) == (start, end)
        for ch in summary.channels.values():
            tm = topics[ch.topic]
            assert set(ch.metadata) == {"offered_qos_profiles", "topic_type_hash"}
            h = ch.metadata["topic_type_hash"]
            assert re.fullmatch(r"RIHS01_[0-9a-f]{64}", h)
            assert h == tm["type_description_hash"] == _package_hash(tm["type"])
            qos = yaml.safe_load(ch.metadata["offered_qos_profiles"])
            assert qos == tm["offered_qos_profiles"]
            assert [list(q) for q in qos] == [JAZZY_QOS_KEYS] * len(qos)
            sch = summary.schemas[ch.schema_id]
            assert sch.encoding == "ros2msg" and sch.name == tm["type"]
            pkg, _, name = tm["type"].split("/")
            msgfile = (Path(sys.prefix) / "share" / pkg / "msg" / f"{name}.msg").read_text()
            # rosbag2's LocalMessageDefinitionSource: the .msg file, then its dependencies.
            head, *deps = sch.data.decode().split("\n" + "=" * 80 + "\nMSG: ")
            assert head == msgfile
            for dep in deps:
                dname, body = dep.split("\n", 1)
                dpkg, dtype = dname.split("/")
                assert body == (Path(sys.prefix) / "share" / dpkg / "msg" / f"{dtype}.msg"
                                ).read_text(), dname
            if "Header header" in head:
                assert "std_msgs/Header" in [d.split("\n")[0] for d in deps]
        # starting_time / duration: the first and last message log times.
        first = next(reader.iter_messages())[2].log_time
        last = next(reader.iter_messages(reverse=True))[2].log_time
    assert (first, last) == (start, end)

    with Reader(bag) as r:
        assert r.ros_distro == "jazzy"
        assert (r.start_time, r.end_time) == (start, end + 1)  # rosbags: end is exclusive
        for c in r.connections:
            assert c.digest == topics[c.topic]["type_description_hash"]
            assert c.ext.serialization_format == "cdr"
            assert [bagio.qos_summary(q) for q in c.ext.offered_qos_profiles] == \
                [bagio.qos_summary(q) for q in bagio.contract_qos(c.topic)]
    with AnyReader([bag], default_typestore=bagio.typestore()) as r:
        assert {c.topic: c.digest for c in r.connections} == \
            {t: tm["type_description_hash"] for t, tm in topics.items()}
        for c in r.connections:
            assert c.digest == bagio.typestore().hash_rihs01(c.msgtype)  # = computed RIHS01
        conn, t, raw = next(r.messages())
        assert t == start and r.deserialize(raw, conn.msgtype) is not None


def test_small_bag_is_what_jazzy_rosbag2_writes(small_bag):
    _check_jazzy_bag(small_bag)


@pytest.mark.skipif(not SHIPPED.is_dir(), reason="bags/teacher_demo not generated")
def test_shipped_bag_is_what_jazzy_rosbag2_writes():
    _check_jazzy_bag(SHIPPED)


def test_yaml_is_yaml_cpp_style():
    """The emitter rosbag2's files are matched with: block style, sequences indented under
    their key, ~ for null, "" for empty strings, quotes where a plain scalar would misread."""
    doc = {"a": [{"b": 1, "c": {"d": ""}}, "x"], "e": None, "f": [], "g": "true", "h": "09",
           "i": False, "j": "/topic/name", "k": "a: b"}
    text = bagio.to_yaml(doc)
    assert text == ("a:\n  - b: 1\n    c:\n      d: \"\"\n  - x\ne: ~\nf: []\n"
                    "g: \"true\"\nh: \"09\"\ni: false\nj: /topic/name\nk: \"a: b\"")
    assert yaml.safe_load(text) == doc


# ----------------------------------------------------------------------- repair
def test_cut_short_bag_is_readable_and_repaired(small_bag, tmp_path):
    part = tmp_path / "rec.partial"
    part.mkdir()
    src = small_bag / "demo_0.mcap"
    data = src.read_bytes()
    # A crash: no metadata.yaml, the file ends in the middle of a chunk.
    (part / "rec_0.mcap").write_bytes(data[: int(len(data) * 0.6)])
    with pytest.raises(bagio.BagError, match="metadata.yaml: missing.*bag-repair"):
        bagio.bag_info(part)
    channels, msgs, truncated = bagio.salvage(part)
    assert truncated and 0 < len(msgs) < meta_of(small_bag)["message_count"]
    full = bagio.read_messages(small_bag)
    # What is salvaged is exactly a prefix (complete chunks) of the recording.
    assert [(channels[c][0], t) for c, t, _ in msgs] == [(tp, t) for tp, t, _ in full[:len(msgs)]]
    r = subprocess.run([sys.executable, "-m", "mirrorbot_ros.cli", "bag-repair", str(part)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert f"saved {len(msgs)} messages" in r.stdout
    out = tmp_path / "rec"
    assert not part.exists() and (out / "rec_0.mcap").is_file()
    assert meta_of(out)["message_count"] == len(msgs)
    _independent_check(out, 1)
    _check_jazzy_bag(out)  # the repaired bag is rosbag2's format too (hashes kept)
    d = bagio.load_demonstrations(out)
    assert 0 < len(d["action"]) < 1500


def test_chunks_reach_disk_before_close(tmp_path):
    """A recorder killed with SIGKILL loses only the chunk still in memory."""
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__String as String

    w = bagio.BagWriter(tmp_path / "live", chunk_bytes=4096).open()
    w.add_topic("/teacher/word", bagio.STRING_TYPE)
    for i in range(500):
        w.write_msg("/teacher/word", i, String(data=f"word {i}"))
    # No close(): read the partial file as another process would after a kill -9.
    channels, msgs, truncated = bagio.salvage(tmp_path / "live.partial")
    assert truncated and 400 <= len(msgs) < 500
    assert [t for _, t, _ in msgs] == list(range(len(msgs)))
    w.abort()


# ----------------------------------------------------------------- bad input
def test_errors_name_the_file_and_problem(small_bag, tmp_path):
    with pytest.raises(bagio.BagError, match=r"nope: no such bag directory"):
        bagio.bag_info(tmp_path / "nope")
    f = tmp_path / "file.txt"
    f.write_text("hello")
    with pytest.raises(bagio.BagError, match=r"file.txt: not a rosbag2 directory"):
        bagio.bag_info(f)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(bagio.BagError, match=r"empty: not a rosbag2 directory"):
        bagio.load_demonstrations(empty)
    garbage = tmp_path / "garbage"
    garbage.mkdir()
    (garbage / "metadata.yaml").write_text("{ not: [yaml")
    with pytest.raises(bagio.BagError, match=r"garbage/metadata.yaml: not readable"):
        bagio.bag_info(garbage)
    # Truncated .mcap with its metadata still there.
    trunc = tmp_path / "trunc"
    shutil.copytree(small_bag, trunc)
    mc = trunc / "demo_0.mcap"
    mc.write_bytes(mc.read_bytes()[:5000])
    with pytest.raises(bagio.BagError, match=r"trunc/demo_0.mcap: truncated MCAP file"):
        bagio.load_demonstrations(trunc)
    # Not an MCAP file at all.
    mc.write_bytes(b"SQLite format 3\x00" + b"\x00" * 100)
    with pytest.raises(bagio.BagError, match=r"demo_0.mcap: not an MCAP file"):
        bagio.bag_info(trunc)
    r = subprocess.run([sys.executable, "-m", "mirrorbot_ros.cli", "bag-info", str(trunc)],
                       capture_output=True, text=True)
    assert r.returncode == 1 and "not an MCAP file" in r.stderr and "Traceback" not in r.stderr


def test_wrong_type_bag_is_refused(tmp_path):
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__String as String

    with bagio.BagWriter(tmp_path / "words") as w:
        for topic in bagio.STEP_TOPICS:
            w.add_topic(topic, bagio.STRING_TYPE, [])
            w.write_msg(topic, 0, String(data="go"))
    with pytest.raises(bagio.BagError, match=r"words: /teacher/pose has type std_msgs/msg/String, "
                                             r"expected geometry_msgs/msg/PoseStamped"):
        bagio.load_demonstrations(tmp_path / "words")
    with bagio.BagWriter(tmp_path / "noposes") as w:
        w.add_topic("/teacher/word", bagio.STRING_TYPE)
        w.write_msg("/teacher/word", 0, String(data="go"))
    with pytest.raises(bagio.BagError, match=r"noposes: has no /teacher/pose topic"):
        bagio.load_demonstrations(tmp_path / "noposes")


def test_existing_output_is_never_clobbered_half_way(small_bag, tmp_path):
    from rosbags.typesys.stores.ros2_jazzy import std_msgs__msg__String as String

    out = tmp_path / "out"
    shutil.copytree(small_bag, out)
    before = sorted((p.name, p.stat().st_size) for p in out.iterdir())
    with pytest.raises(bagio.BagError, match="exists already; pass --force"):
        bagio.BagWriter(out)
    # A forced rewrite that fails half-way leaves the old bag exactly as it was.
    with pytest.raises(RuntimeError):
        with bagio.BagWriter(out, force=True) as w:
            w.add_topic("/teacher/word", bagio.STRING_TYPE)
            w.write_msg("/teacher/word", 0, String(data="go"))
            raise RuntimeError("crash while writing")
    assert sorted((p.name, p.stat().st_size) for p in out.iterdir()) == before
    assert not (tmp_path / "out.partial").exists()
    # A forced rewrite that completes replaces it.
    with bagio.BagWriter(out, force=True) as w:
        w.add_topic("/teacher/word", bagio.STRING_TYPE)
        w.write_msg("/teacher/word", 0, String(data="go"))
    assert bagio.bag_info(out).message_count == 1


# ------------------------------------------------------- online == offline
def _online_student(bag, total_steps):
    """What the online student does: decode messages as they arrive, pair by stamp, learn."""
    from mirrorbot_ros import conv as rosconv
    from mirrorbot_student.codes import language_code, motor_code, vision_code_world
    from mirrorbot_student.models import SingleLayerStudent

    model = SingleLayerStudent(
        config="paper", seed=5, total_steps=total_steps, backend="reference"
    )
    parts, prev_action = {}, None
    for topic, msg in ((t, m) for t, _, m in bagio.read_messages(bag, set(bagio.STEP_TOPICS))):
        key = rosconv.stamp_to_ns(msg.header.stamp)
        parts.setdefault(key, {})[topic] = msg
        step = parts[key]
        if len(step) < 3:
            continue
        del parts[key]
        pose = rosconv.pose_from_msg(step["/teacher/pose"])
        action = rosconv.twist_to_action(step["/teacher/cmd_vel"])
        word = rosconv.marker_word(step["/teacher/behaviour"])
        changed = prev_action is not None and action != prev_action
        prev_action = action
        model.partial_fit(np.asarray(vision_code_world(pose), np.float32).reshape(-1),
                          motor_code(action), language_code(word), changed)
    return model


def test_same_demonstration_same_weights_online_and_offline(tmp_path):
    from mirrorbot_student.models import load_model

    bag = make_bag(tmp_path / "short", 300, seed=1)
    online = _online_student(bag, 300)
    assert online.n_steps_seen_ == 300
    out = tmp_path / "single.npz"
    r = subprocess.run([sys.executable, "-m", "mirrorbot_ros.cli", "train", "--model", "single",
                        "--steps", "300", "--seed", "5", "--bag", str(bag), "--backend",
                        "reference", "--no-progress", "--out", str(out)],
                       capture_output=True, text=True, env={**os.environ})
    assert r.returncode == 0, r.stderr
    offline = load_model(out)
    for name in online.ARRAYS:
        np.testing.assert_array_equal(getattr(offline, name), getattr(online, name), err_msg=name)


@pytest.mark.skipif(not SHIPPED.is_dir(), reason="bags/teacher_demo not generated")
def test_shipped_bag_is_the_current_teachers_loop():
    """The first 2,000 steps of the shipped bag are demonstrations(.., seed=0) of today's teacher
    (fails when the teacher changes and the bag is stale: regenerate it, docs/bags.md)."""
    from mirrorbot_ros import conv as rosconv
    from mirrorbot_teacher.sequencer import demonstrations

    n = 2000
    parts = {}
    for topic, msgtype, _, raw in bagio.iter_raw(SHIPPED, set(bagio.STEP_TOPICS),
                                                 stop_ns=n * 100_000_000):
        msg = bagio.deserialize(raw, msgtype)
        parts.setdefault(rosconv.stamp_to_ns(msg.header.stamp), {})[topic] = msg
    stamps = sorted(parts)
    assert stamps == [k * 100_000_000 for k in range(n)]
    ref = demonstrations(n, seed=0)
    got_action = [rosconv.twist_to_action(parts[s]["/teacher/cmd_vel"]) for s in stamps]
    got_word = [parts[s]["/teacher/behaviour"].text for s in stamps]
    got_pose = np.array([rosconv.pose_from_msg(parts[s]["/teacher/pose"]) for s in stamps])
    assert got_action == ref["action"].tolist()
    assert got_word == ref["word"].tolist()
    np.testing.assert_allclose(got_pose, ref["pose"], atol=1e-12)
    assert meta_of(SHIPPED)["topics_with_message_count"][0]["message_count"] > 100_000


def test_epochs_pass_over_the_bag_again(tmp_path):
    """--epochs 2 trains on the recorded steps twice, in order: the same weights as feeding the
    steps online twice; without --bag it is refused."""
    from mirrorbot_student.models import load_model

    bag = make_bag(tmp_path / "short", 150, seed=2)
    out = tmp_path / "single2.npz"
    cmd = [sys.executable, "-m", "mirrorbot_ros.cli", "train", "--model", "single",
           "--steps", "300", "--seed", "5", "--backend", "reference", "--no-progress"]
    r = subprocess.run(cmd + ["--bag", str(bag), "--epochs", "2", "--out", str(out)],
                       capture_output=True, text=True, env={**os.environ})
    assert r.returncode == 0, r.stderr
    offline = load_model(out)
    assert offline.n_steps_seen_ == 300
    demos = bagio.load_demonstrations(bag)
    twice = {k: np.concatenate([np.asarray(v)] * 2) for k, v in demos.items()}
    from mirrorbot_student.models import encode_demos, make_model
    ref = make_model("single", config="paper", seed=5, total_steps=300, backend="reference")
    ref.fit(encode_demos(twice, 300))
    for name in ref.ARRAYS:
        np.testing.assert_array_equal(getattr(offline, name), getattr(ref, name), err_msg=name)
    r = subprocess.run(cmd + ["--epochs", "2", "--out", str(tmp_path / "x.npz")],
                       capture_output=True, text=True, env={**os.environ})
    assert r.returncode == 2 and "--epochs goes with --bag" in r.stderr
    assert not (tmp_path / "x.npz").exists()
    # best asks for recovery demonstrations, which a recorded bag cannot hold: said, and the
    # weight file records what was done
    r = subprocess.run(
        cmd + ["--bag", str(bag), "--config", "best", "--out", str(tmp_path / "b.npz"),
               "--set", "candidate_validation_episodes=2"],      # a short practice
        capture_output=True, text=True, env={**os.environ}
    )
    assert r.returncode == 0, r.stderr
    assert "recovery=0.1 of the best config does not apply" in r.stderr
    assert load_model(tmp_path / "b.npz").params["recovery"] == 0.0


@pytest.mark.parametrize("flag,value,expected", [
    ("--recovery", "1.5", "a probability in [0, 1]"),
    ("--recovery-run", "0.5", "a mean run length >= 1")])
def test_make_demo_bag_refuses_a_bad_recovery_flag_by_its_name(tmp_path, capsys, flag, value,
                                                               expected):
    import make_demo_bag

    with pytest.raises(SystemExit) as exc:
        make_demo_bag.main(["--steps", "10", "--out", str(tmp_path / "bad"), flag, value])
    last = capsys.readouterr().err.strip().splitlines()[-1]
    want = f"{flag} must be {expected}, got {float(value)!r}"
    assert exc.value.code == 2 and last.endswith(want), last
    assert not (tmp_path / "bad").exists()


def test_make_demo_bag_over_an_existing_bag_is_one_line_and_keeps_it(tmp_path, capsys):
    import make_demo_bag

    out = tmp_path / "bag"
    assert make_demo_bag.main(["--steps", "20", "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    capsys.readouterr()
    assert make_demo_bag.main(["--steps", "30", "--seed", "1", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err == f"make_demo_bag: {out}: exists already; pass --force to replace it\n", err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_injected_recovery_steps_are_paired_counted_and_not_learned(tmp_path):
    """A bag of a teacher with recovery perturbations (the node's 'recovery' parameter): its
    demonstrated steps are the loop's demonstrations with that option, the injected steps are
    counted before the step they precede, and training learns the demonstrations only."""
    from mirrorbot_student.models import encode_demos, load_model, make_model
    from mirrorbot_student.online import StreamLearner
    from mirrorbot_teacher.sequencer import demonstrations

    bag = make_bag(tmp_path / "rec", 800, seed=2, recovery=0.2, recovery_run=2.0)
    demos = bagio.load_demonstrations(bag)
    full = demonstrations(800, seed=2, perturb=0.2, perturb_run=2.0, include_perturbations=True)
    teacher = full["teacher"]
    m = int(teacher.sum())
    assert 0 < 800 - m and len(demos["pose"]) == m
    np.testing.assert_array_equal(demos["action"], full["action"][teacher])
    np.testing.assert_array_equal(demos["word"], full["word"][teacher])
    np.testing.assert_array_equal(demos["motor_changed"],
                                  demonstrations(m, seed=2, perturb=0.2, perturb_run=2.0)[
                                      "motor_changed"])
    # injected steps before each demonstrated one, counted on the loop's own flags
    before = np.diff(np.r_[0, np.cumsum(~teacher)[teacher]])
    np.testing.assert_array_equal(demos["injected_before"], before)
    out = tmp_path / "rec.npz"
    r = subprocess.run([sys.executable, "-m", "mirrorbot_ros.cli", "train", "--model", "single",
                        "--steps", str(m), "--seed", "5", "--bag", str(bag), "--backend",
                        "reference", "--no-progress", "--out", str(out)],
                       capture_output=True, text=True, env={**os.environ})
    assert r.returncode == 0, r.stderr
    trained = load_model(out)
    assert trained.training_["teacher_injected_steps"] == int(before.sum()) > 0
    assert trained.params["recovery"] == 0.0          # the trainer injected nothing itself
    ref = make_model("single", config="paper", seed=5, total_steps=m, backend="reference")
    StreamLearner(ref).add_encoded(*encode_demos(demonstrations(
        m, seed=2, perturb=0.2, perturb_run=2.0), m)).flush()
    for name in ref.ARRAYS:
        np.testing.assert_array_equal(getattr(trained, name), getattr(ref, name), err_msg=name)
