# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""``mirrorbot bag-convert -i IN [-i IN ...] -o OUTPUT_OPTIONS.yaml`` (our ``ros2 bag convert``).

Reads one or more bags, merged in log-time order, and writes each output bag its options
file names, as rosbag2's ``convert`` does. The options file is rosbag2's::

    output_bags:
    - uri: runs/pick_only            # a new bag directory
      storage_id: mcap
      topics: [/teacher/pose, /teacher/cmd_vel, /teacher/behaviour]
      regex: /s[0-9]+/.*             # also the topics whose whole name matches
      exclude_topics: [/clock]
      exclude_regex: .*/activations/.*
      start_time_ns: 1000000000      # the log-time window, both ends included
      end_time_ns: 9000000000
      max_bagfile_duration: 60       # split the output (seconds, or max_bagfile_size bytes)

``all_topics: true`` takes every topic; ``topic_types`` / ``exclude_topic_types`` choose by
type. Messages are copied byte for byte, each topic with its recorded QoS. The keys a live
recording alone uses (``use_sim_time``, ``node_prefix``, ...) are ignored, as rosbag2's
convert ignores them; a key that would change the output in a way not done here
(services, per-message compression, snapshots) is refused in one line, as is a bad value.
No rclpy: bags are read and written with rosbags.
"""
from __future__ import annotations

import argparse
import heapq
import re
import sys
from dataclasses import dataclass
from pathlib import Path

from mirrorbot_ros import bagio

#: What the output options of one bag may set here (rosbag2's StorageOptions and
#: RecordOptions names); the topic choice's lists of names first.
LIST_KEYS = ("topics", "topic_types", "exclude_topics", "exclude_topic_types")
CHOICE_KEYS = ("all_topics", "regex", "exclude_regex", *LIST_KEYS)
SUPPORTED_KEYS = ("uri", "storage_id", *CHOICE_KEYS, "start_time_ns", "end_time_ns",
                  "max_bagfile_size", "max_bagfile_duration", "storage_preset_profile")
#: rosbag2 keys of a live recording: no meaning for a conversion (rosbag2 ignores them too).
IGNORED_KEYS = ("is_discovery_disabled", "rmw_serialization_format", "topic_polling_interval",
                "node_prefix", "include_hidden_topics", "include_unpublished_topics",
                "ignore_leaf_topics", "start_paused", "use_sim_time", "max_cache_size",
                "disable_keyboard_controls", "compression_queue_size", "compression_threads",
                "compression_threads_priority", "topic_qos_profile_overrides", "custom_data",
                "storage_config_uri")
#: Preset profiles of rosbag2's MCAP plugin -> chunk compression here.
PRESETS = {"none": "zstd", "zstd_fast": "zstd", "zstd_small": "zstd", "fastwrite": "none"}


@dataclass
class Output:
    """One output bag of the options file, checked."""

    uri: Path
    chosen: object
    window: tuple          # (start ns or None, end ns or None), both included
    max_bytes: int
    max_seconds: float
    compression: str


def _names(value, key):
    if value is None:
        return []
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ValueError(f"{key}: expected a list of names, got {value!r}")
    return value


def _number(opts, key, kind):
    value = opts.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, kind) or value < 0:
        raise ValueError(f"{key}: expected a number >= 0, got {value!r}")
    return value


def _output(opts, k):
    """The checked :class:`Output` of ``output_bags[k]``; ValueError names what is wrong."""
    where = f"output_bags[{k}]"
    if not isinstance(opts, dict):
        raise ValueError(f"{where}: expected a mapping of options, got {opts!r}")
    bad = sorted(set(opts) - set(SUPPORTED_KEYS) - set(IGNORED_KEYS))
    if bad:
        raise ValueError(f"{where}: {bad[0]!r} is not supported here (options: "
                         f"{', '.join(SUPPORTED_KEYS)})")
    try:
        return _checked_output(opts)
    except (ValueError, re.error) as exc:
        raise ValueError(f"{where}: {exc}") from None


def _checked_output(opts):
    if not isinstance(opts.get("uri"), str) or not opts["uri"]:
        raise ValueError("uri: expected the output bag's directory")
    if opts.get("storage_id", "mcap") not in ("mcap", ""):
        raise ValueError(f"storage_id {opts['storage_id']!r}: only 'mcap' is written here")
    preset = opts.get("storage_preset_profile", "none")
    if preset not in PRESETS:
        raise ValueError(f"storage_preset_profile {preset!r}: expected one of {list(PRESETS)}")
    lists = {key: _names(opts.get(key), key) for key in LIST_KEYS}
    if not (opts.get("all_topics") or lists["topics"] or lists["topic_types"]
            or opts.get("regex")):
        raise ValueError("no topic chosen: set all_topics, topics, topic_types or regex")
    chosen = bagio.topic_chooser(bool(opts.get("all_topics")), lists["topics"], opts.get("regex"),
                                 lists["topic_types"], lists["exclude_topics"],
                                 opts.get("exclude_regex"), lists["exclude_topic_types"])
    window = (_number(opts, "start_time_ns", int), _number(opts, "end_time_ns", int))
    return Output(Path(opts["uri"]), chosen, window,
                  _number(opts, "max_bagfile_size", int) or 0,
                  _number(opts, "max_bagfile_duration", (int, float)) or 0, PRESETS[preset])


def load_options(path):
    """The :class:`Output` list of a rosbag2 output options file; ValueError, one line."""
    where = f"-o {path}"
    doc = bagio.read_options_yaml(path, where)
    bags = doc.get("output_bags") if isinstance(doc, dict) else None
    if not isinstance(bags, list) or not bags:
        raise ValueError(f"{where}: expected 'output_bags:', a list of output bag options")
    try:
        outputs = [_output(opts, k) for k, opts in enumerate(bags)]
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    uris = [o.uri.resolve() for o in outputs]
    if len(set(uris)) < len(uris):
        raise ValueError(f"{where}: two output bags have one uri")
    return outputs


def _inputs_topics(infos):
    """``{topic: TopicStat}`` over the inputs; BagError when two give a topic two types."""
    topics = {}
    for info in infos:
        for t in info.topics:
            first = topics.setdefault(t.name, t)
            if first.type != t.type:
                raise bagio.BagError(f"{info.path}: topic {t.name} is {t.type}, but "
                                     f"{first.type} in an earlier input")
    return topics


def _union_window(outputs):
    """The log times any output takes, as iter_raw's ``[start, stop)`` (None: open)."""
    starts, ends = [o.window[0] for o in outputs], [o.window[1] for o in outputs]
    lo = None if None in starts else min(starts)
    hi = None if None in ends else max(ends) + 1
    return lo, hi


def convert(inputs, outputs):
    """Write every output from the inputs merged in log-time order; ``{uri: count}``.

    Each output is written into its own ``.partial`` directory and moved into place when
    complete (:class:`bagio.BagWriter`); on an error none is left half-written.
    """
    infos = [bagio.bag_info(p) for p in inputs]
    topics = _inputs_topics(infos)
    writers = []
    try:
        for out in outputs:
            w = bagio.BagWriter(out.uri, compression=out.compression, max_bytes=out.max_bytes,
                                max_seconds=out.max_seconds).open()
            writers.append(w)
            for t in topics.values():
                if out.chosen(t.name, t.type):
                    w.add_topic(t.name, t.type, t.qos)
        # each input is in log-time order, so a k-way merge is the whole bag's order (ties:
        # the earlier input first)
        lo, hi = _union_window(outputs)
        merged = heapq.merge(*(bagio.iter_raw(i.path, start_ns=lo, stop_ns=hi) for i in infos),
                             key=lambda m: m[2])
        for topic, _, t_ns, raw in merged:
            for out, w in zip(outputs, writers):
                start, end = out.window
                if topic in w.counts and (start is None or t_ns >= start) and (
                        end is None or t_ns <= end):
                    w.write(topic, t_ns, raw)
    except BaseException:
        for w in writers:
            w.abort()
        raise
    return {str(w.close()): sum(w.counts.values()) for w in writers}


def build_parser():
    ap = argparse.ArgumentParser(prog="mirrorbot bag-convert",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("-i", "--input", action="append", nargs="+", required=True,
                    metavar=("URI", "STORAGE_ID"),
                    help="an input bag (and optionally its storage id, mcap); repeat for more")
    ap.add_argument("-o", "--output-options", required=True, metavar="YAML",
                    help="rosbag2's output options file ('output_bags:' list)")
    return ap


def _input_paths(args):
    paths = []
    for entry in args.input:
        if len(entry) > 2:
            raise ValueError(f"-i expects a bag and optionally its storage id, got {entry}")
        if len(entry) == 2 and entry[1] != "mcap":
            raise ValueError(f"-i {entry[0]} {entry[1]}: only 'mcap' bags are read here")
        paths.append(entry[0])
    return paths


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        inputs, outputs = _input_paths(args), load_options(args.output_options)
    except ValueError as exc:
        print(f"mirrorbot bag-convert: {exc}", file=sys.stderr)
        return 2
    try:
        written = convert(inputs, outputs)
    except (bagio.BagError, ValueError) as exc:
        print(f"mirrorbot bag-convert: {exc}", file=sys.stderr)
        return 1
    for uri, n in written.items():
        print(f"mirrorbot bag-convert: wrote {n} messages to {uri}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
