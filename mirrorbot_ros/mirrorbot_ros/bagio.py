# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""rosbag2 / MCAP bags without ROS: write, read, inspect, repair, and load demonstrations.

The bags are rosbag2 directories exactly as a ROS 2 Jazzy ``ros2 bag record -s mcap`` leaves
them, so a real ``ros2 bag play`` and Foxglove open them:

* ``metadata.yaml`` version 9, ``storage_identifier: mcap``, ``serialization_format: cdr``,
  ``ros_distro: jazzy``, per topic the ``offered_qos_profiles`` (in version 9 a YAML list of
  profiles with ``history: keep_last``, ``reliability: reliable`` ..., Jazzy's format) and the
  RIHS01 ``type_description_hash``; keys in rosbag2's order and yaml-cpp's block style
  (``rosbag2_storage/yaml.hpp``, ``qos.cpp``);
* one ``<name>_0.mcap`` file (profile ``ros2``; ``ros2msg`` schemas holding the ``.msg`` file
  with its dependencies appended as rosbag2's ``LocalMessageDefinitionSource`` does; channel
  metadata ``offered_qos_profiles`` as a YAML string and ``topic_type_hash``; a ``rosbag2``
  metadata record whose ``serialized_metadata`` is the bag's metadata, as Jazzy's
  ``MCAPStorage::update_metadata`` writes it) with zstd chunk compression (storage-level, so
  ``compression_mode`` stays empty, as with Jazzy's ``--storage-preset-profile zstd_fast``).

Writing goes through ``rosbags`` (``Writer(version=9, storage_plugin=MCAP)``) into
``<out>.partial/``, renamed to ``<out>`` only when the bag is complete, so an existing output is
never clobbered half-way. Chunks are flushed to disk as soon as they close (by size, and for a
live recording also every ``chunk_seconds``), so a recorder killed with SIGKILL leaves a
``.partial`` bag readable up to its last complete chunk; :func:`repair` rewrites it whole.

This module imports no ``rclpy``: messages are (de)serialised with the ``rosbags`` Jazzy
typestore, whose CDR is byte-identical to ``rclpy.serialization``; type hashes and message
definitions are read from the installed ROS packages' ``share/`` files when present.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import struct
import sys
import time
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np
import yaml

from mirrorbot_ros import contract

# The contract's facts, under the names the bag code and its callers use.
POSE_TYPE, TWIST_TYPE, MARKER_TYPE, MARKER_ARRAY_TYPE, STRING_TYPE, CLOCK_TYPE = (
    contract.POSE, contract.TWIST, contract.MARKER, contract.MARKER_ARRAY, contract.STRING,
    contract.CLOCK)
#: topic -> message type: what `record` records by default (the teacher side) and the whole
#: contract (so a late-discovered recording of it gets the right types too).
TEACHER_TOPICS = {name: contract.TOPIC[name].type for name in contract.TEACHER_TOPICS}
CONTRACT_TOPICS = {t.name: t.type for t in contract.TOPICS}
#: The three topics paired into one training step by equal header.stamp.
STEP_TOPICS = {name: contract.TOPIC[name].type for name in contract.STEP_TOPICS}
DONE_TOPIC = contract.DONE_TOPIC

#: What Jazzy's rosbag2 writes as metadata version and ``ros_distro`` (from $ROS_DISTRO there).
METADATA_VERSION = 9
ROS_DISTRO = "jazzy"

#: RMW_DURATION_INFINITE as rosbag2 writes it for unset deadline/lifespan/lease.
INFINITE = (9223372036, 854775807)
PARTIAL_SUFFIX = ".partial"
_MCAP_MAGIC = b"\x89MCAP0\r\n"
_MSG_HEAD = struct.Struct("<BQHIQQ")


class BagError(ValueError):
    """A bag that is missing, truncated, not a bag, or not of the expected content."""


_TYPESTORE = None


def typestore():
    """The rosbags ROS 2 Jazzy typestore, loaded once."""
    global _TYPESTORE
    if _TYPESTORE is None:
        from rosbags.typesys import Stores, get_typestore
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


# ------------------------------------------------------- type hashes and message definitions
def _share_dirs():
    """The ``share/`` directories of the ament prefixes (the venv's, where the wheels put them)."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    dirs = []
    for prefix in prefixes + [sys.prefix]:
        d = Path(prefix) / "share"
        if d.is_dir() and d not in dirs:
            dirs.append(d)
    return dirs


def _interface_file(msgtype, ext):
    """``share/<pkg>/<kind>/<Type>.<ext>`` of an installed package, or None."""
    parts = msgtype.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        return None
    pkg, kind, name = parts
    for d in _share_dirs():
        f = d / pkg / kind / f"{name}.{ext}"
        if f.is_file():
            return f
    return None


def installed_type_hash(msgtype):
    """The RIHS01 hash the installed package ships for ``msgtype``, or None.

    From its type description JSON, ``share/<pkg>/msg/<Type>.json``: what rclpy/rmw announce
    on the graph.
    """
    f = _interface_file(msgtype, "json")
    if f is None:
        return None
    try:
        for entry in json.loads(f.read_text(encoding="utf8")).get("type_hashes", []):
            if entry.get("type_name") == msgtype:
                return entry.get("hash_string")
    except (OSError, ValueError, AttributeError):
        return None
    return None


def type_hash(msgtype):
    """RIHS01 hash of a type: the installed package's, else computed by the rosbags typestore."""
    return installed_type_hash(msgtype) or typestore().hash_rihs01(msgtype)


#: rosbag2's LocalMessageDefinitionSource: field types of a .msg ("pkg/Type" in "pkg/Type[] x").
_MSG_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
               "int32", "uint32", "int64", "uint64", "string"}
_DELIMITER = "=" * 80 + "\nMSG: "


def installed_msgdef(msgtype):
    r"""The schema text Jazzy's rosbag2 records for ``msgtype``, or None if a .msg is missing.

    As ``rosbag2_cpp::LocalMessageDefinitionSource::get_full_text``: the installed ``.msg`` file
    as it is (comments included), then each dependency not seen yet, in sorted order and depth
    first, after ``"\n" + "=" * 80 + "\nMSG: pkg/Type\n"``.
    """
    seen = set()

    def text_of(name):
        f = _interface_file(name, "msg")
        if f is None:
            raise LookupError(name)
        return f.read_text(encoding="utf8")

    def append(name, package, depth):
        if depth <= 0:
            raise LookupError(name)
        text = text_of(name)
        deps = set()
        for m in _MSG_FIELD_TYPE.finditer(text):
            t = m.group(1)
            if t not in _PRIMITIVES:
                deps.add(t if "/" in t else f"{package}/{t}")
        out = text
        for dep in sorted(deps):
            if dep not in seen:
                seen.add(dep)
                out += "\n" + _DELIMITER + dep + "\n" + append(dep, dep.split("/")[0], depth - 1)
        return out

    try:
        return append(msgtype, msgtype.split("/")[0], 50)
    except (LookupError, OSError, UnicodeDecodeError):
        return None


# ------------------------------------------------------------- metadata as rosbag2 writes it
#: Key order of rosbag2's YAML encoders (rosbag2_storage/yaml.hpp, qos.cpp; Jazzy, version 9).
_BAG_KEYS = ("version", "storage_identifier", "duration", "starting_time", "message_count",
             "topics_with_message_count", "compression_format", "compression_mode",
             "relative_file_paths", "files", "custom_data", "ros_distro")
_TOPIC_KEYS = ("name", "type", "serialization_format", "offered_qos_profiles",
               "type_description_hash")
_FILE_KEYS = ("path", "starting_time", "duration", "message_count")
_QOS_KEYS = ("history", "depth", "reliability", "durability", "deadline", "lifespan",
             "liveliness", "liveliness_lease_duration", "avoid_ros_namespace_conventions")
_PLAIN = re.compile(r"[A-Za-z0-9_/.][A-Za-z0-9_/.+-]*")
_NOT_PLAIN = re.compile(r"[-+]?(\.?[0-9].*|\.(inf|nan))|~|null|true|false|yes|no|on|off|y|n",
                        re.IGNORECASE)


def _ordered(d, keys):
    """``d`` with ``keys`` first in that order (then anything else, as found)."""
    return {**{k: d[k] for k in keys if k in d}, **{k: v for k, v in d.items() if k not in keys}}


def _qos_node(q):
    return _ordered({k: (_ordered(v, ("sec", "nsec")) if isinstance(v, dict) else v)
                     for k, v in q.items()}, _QOS_KEYS)


def jazzy_bag_metadata(info):
    """A ``rosbag2_bagfile_information`` mapping in rosbag2's key order, ``ros_distro`` jazzy."""
    info = dict(info)
    info["version"] = METADATA_VERSION
    info["ros_distro"] = ROS_DISTRO
    topics = []
    for entry in info.get("topics_with_message_count") or []:
        tm = dict(entry["topic_metadata"])
        tm["offered_qos_profiles"] = [_qos_node(q) for q in tm.get("offered_qos_profiles") or []]
        topics.append(_ordered({"topic_metadata": _ordered(tm, _TOPIC_KEYS),
                                "message_count": entry["message_count"]},
                               ("topic_metadata", "message_count")))
    info["topics_with_message_count"] = topics
    info["files"] = [_ordered(f, _FILE_KEYS) for f in info.get("files") or []]
    return _ordered(info, _BAG_KEYS)


def _yaml_scalar(v):
    if v is None:
        return "~"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, dict):
        return "{}"
    if isinstance(v, list):
        return "[]"
    s = str(v)
    if _PLAIN.fullmatch(s) and not _NOT_PLAIN.fullmatch(s):
        return s
    return json.dumps(s)  # a YAML double-quoted scalar (yaml-cpp writes "" for empty strings)


def _yaml_lines(node, indent):
    pad = " " * indent
    lines = []
    items = node.items() if isinstance(node, dict) else ((None, v) for v in node)
    for key, value in items:
        head = f"{pad}{key}:" if key is not None else f"{pad}-"
        if isinstance(value, (dict, list)) and value:
            sub = _yaml_lines(value, indent + 2)
            if key is None and isinstance(value, dict):
                lines.append(f"{pad}- " + sub[0][indent + 2:])  # "- first_key: ..."
                lines += sub[1:]
            else:
                lines.append(head)
                lines += sub
        else:
            lines.append(f"{head} {_yaml_scalar(value)}")
    return lines


def to_yaml(node):
    """YAML text of plain data in yaml-cpp's default block style, as rosbag2 emits it.

    2-space indents, sequences indented under their key, ``~`` for null, ``""`` for an empty
    string, no trailing newline.
    """
    if isinstance(node, (dict, list)) and node:
        return "\n".join(_yaml_lines(node, 0))
    return _yaml_scalar(node)


def qos_yaml(profiles):
    """Channel metadata ``offered_qos_profiles`` of a list of rosbags ``Qos``.

    As rosbag2's ``serialize_rclcpp_qos_vector``: a YAML sequence of version-9 profiles.
    """
    from rosbags.rosbag2.metadata import dump_qos_v9

    return to_yaml([_qos_node(q) for q in dump_qos_v9(list(profiles))])


# ----------------------------------------------------------------------------------- QoS
def make_qos(reliability="reliable", durability="volatile", depth=10, history="keep_last"):
    """A rosbags ``Qos`` profile (deadline/lifespan/lease infinite, liveliness automatic).

    Parameters
    ----------
    reliability : {'reliable', 'best_effort'}
    durability : {'volatile', 'transient_local'}
    depth : int
    history : {'keep_last', 'keep_all'}
    """
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)

    def member(enum, value, what):
        try:
            return enum.__members__[str(value).upper()]
        except KeyError:
            raise ValueError(f"unknown QoS {what} {value!r}; expected one of "
                             f"{[m.lower() for m in enum.__members__]}") from None

    inf = QosTime(*INFINITE)
    return Qos(member(QosHistory, history, "history"), int(depth),
               member(QosReliability, reliability, "reliability"),
               member(QosDurability, durability, "durability"), inf, inf,
               QosLiveliness.AUTOMATIC, inf, False)


def contract_qos(topic):
    """The offered QoS of a contract topic, as a one-element list of rosbags ``Qos``."""
    spec = contract.qos_of(topic)
    return [make_qos(spec.reliability, spec.durability, spec.depth)]


def qos_summary(qos):
    """Short text of a rosbags ``Qos`` ('reliable/transient_local/keep_last(1)')."""
    return (f"{qos.reliability.name.lower()}/{qos.durability.name.lower()}/"
            f"{qos.history.name.lower()}({qos.depth})")


# -------------------------------------------------------------------------------- writing
def _storage_class():
    """rosbags' MCAP storage, with rosbag2's file name, disk flush per chunk, timed chunks."""
    from rosbags.rosbag2.storage_mcap import McapWriter

    class _Storage(McapWriter):
        def __init__(self, path, compression, *, directory, filename, chunk_seconds, level,
                     chunk_bytes):
            super().__init__(path, compression)
            # rosbag2 names the files '<bag>_<k>.mcap' after the final directory, not the
            # '.partial' one we write into, and keeps them side by side in it (rosbags'
            # writer has a directory of its own for each); the open handle survives the move.
            new = directory / filename
            os.replace(self.path, new)
            self.path = new
            if self.compression and level is not None:
                from backports import zstd
                self.compressor = partial(zstd.compress, level=level)
            self.chunk_seconds = chunk_seconds
            self.chunk_bytes = chunk_bytes
            self._last_close = time.monotonic()

        def add_connection(self, connection, offered_qos_profiles):
            # As rosbags' McapWriter.add_connection, with the channel metadata Jazzy's
            # MCAPStorage::create_topic writes: the QoS YAML and the RIHS01 type hash.
            from io import BytesIO

            from rosbags.rosbag2.storage_mcap import Channel, write_channel, write_string

            metadata = BytesIO()
            for key, value in (("offered_qos_profiles",
                                qos_yaml(connection.ext.offered_qos_profiles)),
                               ("topic_type_hash", connection.digest or "")):
                write_string(metadata, key)
                write_string(metadata, value)
            self.channels.append(Channel(connection.id, connection.msgtype, connection.topic,
                                         connection.ext.serialization_format,
                                         metadata.getvalue()))
            self.channel_stats[connection.id] = 0
            write_channel(self.chunk.bio, self.channels[-1], self.schemas)

        def close(self, version, metadata):
            # The 'rosbag2' metadata record: serialized_metadata = the bag's metadata as
            # rosbag2's MetadataIo::serialize_metadata writes it (the same mapping as
            # metadata.yaml's rosbag2_bagfile_information, yaml-cpp style).
            self.bag_metadata = jazzy_bag_metadata(yaml.safe_load(metadata))
            super().close(version, to_yaml(self.bag_metadata))

        def close_chunk(self):
            super().close_chunk()
            # A chunk on disk survives a SIGKILL of this process (page cache), one in the
            # Python buffer does not.
            self.bio.flush()
            self._last_close = time.monotonic()

        def write(self, connection, timestamp, data):
            # As rosbags' McapWriter.write, with our chunk size (bigger chunks compress better).
            self.message_start_time = min(timestamp, self.message_start_time)
            self.message_end_time = max(timestamp, self.message_end_time)
            self.channel_stats[connection.id] += 1
            chunk = self.chunk
            chunk.message_start_time = min(timestamp, chunk.message_start_time)
            chunk.message_end_time = max(timestamp, chunk.message_end_time)
            chunk.msgs[connection.id].append((timestamp, chunk.bio.tell()))
            # Message record: opcode 0x05, length, channel id, sequence, log and publish time.
            chunk.bio.write(_MSG_HEAD.pack(0x05, 22 + len(data), connection.id, 0, timestamp,
                                           timestamp))
            chunk.bio.write(data)
            if chunk.bio.tell() > self.chunk_bytes or (
                    self.chunk_seconds is not None
                    and time.monotonic() - self._last_close >= self.chunk_seconds):
                self.close_chunk()

    return _Storage


class BagWriter:
    """Write a rosbag2 (MCAP, CDR, metadata v9) directory safely.

    Parameters
    ----------
    out : str or Path
        The bag directory to create.
    force : bool
        Replace an existing ``out`` (only once the new bag is complete).
    compression : {'zstd', 'none'}
        MCAP chunk compression.
    level : int or None
        zstd level (None = the library default, 3).
    chunk_bytes : int
        Close a chunk once it holds this many (uncompressed) bytes (rosbags: 1 MiB).
    chunk_seconds : float or None
        Also close (and flush) a chunk after this many wall-clock seconds: for live
        recordings, bounds what a crash can lose.
    max_bytes, max_seconds : int, float or None
        Split the bag, as rosbag2's ``--max-bag-size`` / ``--max-bag-duration``: a message
        that would go into a file already this large (bytes on disk and in its open chunk)
        or this long (log time since its first message) starts the next file,
        ``<bag>_1.mcap``, ``<bag>_2.mcap`` ...; each file is a complete MCAP file with every
        topic, and metadata.yaml lists them all. None or 0: one file.

    Use as a context manager; ``close()`` returns the final path. On an exception the
    partial directory is removed unless ``keep_partial`` is set.
    """

    def __init__(self, out, *, force=False, compression="zstd", level=None, chunk_seconds=None,
                 chunk_bytes=1 << 20, keep_partial=False, work_dir=None, max_bytes=None,
                 max_seconds=None):
        self.out = Path(out)
        if compression not in ("zstd", "none"):
            raise ValueError(f"compression {compression!r}: expected 'zstd' or 'none'")
        if self.out.name in ("", ".", ".."):
            raise ValueError(f"bag output {str(out)!r}: expected a directory name")
        if self.out.exists() and not force:
            raise BagError(f"{self.out}: exists already; pass --force to replace it")
        if self.out.exists() and not self.out.is_dir():
            raise BagError(f"{self.out}: exists and is not a directory; not replacing it")
        self.force = force
        self.compression = compression
        self.level = level
        self.chunk_seconds = chunk_seconds
        self.chunk_bytes = int(chunk_bytes)
        self.keep_partial = keep_partial
        self.partial = (Path(work_dir) if work_dir is not None
                        else self.out.with_name(self.out.name + PARTIAL_SUFFIX))
        for name, v in (("max_bytes", max_bytes), ("max_seconds", max_seconds)):
            if v is not None and not v >= 0:
                raise ValueError(f"{name} must be >= 0 (0: no splitting), got {v}")
        self.max_bytes = int(max_bytes) if max_bytes else None
        self.max_ns = int(max_seconds * 1e9) if max_seconds else None
        self._writer = None
        self._conns = {}
        self._added = []          # add_connection's arguments of every topic, for each file
        self._done_files = []     # the rosbag2 metadata of each file closed so far
        self._file_start = None   # log time of the open file's first message
        self._n_files = 0
        self.counts = {}

    # context manager ------------------------------------------------------------------
    def __enter__(self):
        self.open()
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
        else:
            self.abort()
        return False

    def open(self):
        try:
            self._writer = self._open_writer()
        except OSError as exc:      # no folder, no permission, a file in the way, a full disk
            raise BagError(f"{self.partial}: cannot write a bag there ({exc.strerror or exc})") \
                from None
        return self

    def _open_writer(self):
        self.out.parent.mkdir(parents=True, exist_ok=True)
        self.partial.parent.mkdir(parents=True, exist_ok=True)
        if self.partial.exists():
            if not self.force:
                raise BagError(f"{self.partial}: a partial bag from an earlier run is in the "
                               f"way; repair it with 'mirrorbot bag-repair {self.partial}', "
                               "delete it, or pass --force")
            shutil.rmtree(self.partial)
        self.partial.mkdir()
        return self._file_writer(0)

    def _file_writer(self, k):
        """Open a rosbags writer of the bag's file ``k``, in a directory of its own.

        Its own metadata.yaml goes there, so the bag has none until it is complete.
        """
        from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

        self._n_files = k + 1
        storage = partial(_storage_class(), directory=self.partial,
                          filename=f"{self.out.name}_{k}.mcap",
                          chunk_seconds=self.chunk_seconds, level=self.level,
                          chunk_bytes=self.chunk_bytes)
        writer = Writer(self.partial / f".file_{k}", version=9,
                        storage_plugin=StoragePlugin.MCAP)
        writer.STORAGE_PLUGINS = {StoragePlugin.MCAP: storage}
        if self.compression == "zstd":
            writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        writer.open()
        return writer

    def add_topic(self, topic, msgtype, qos_profiles=None, msgdef=None, rihs01=None):
        """Register a topic (once); returns its connection.

        Parameters
        ----------
        topic : str
        msgtype : str
            'pkg/msg/Type'.
        qos_profiles : list of rosbags Qos, optional
            The publishers' offered profiles (default: the contract's, else none).
        msgdef, rihs01 : str, optional
            Message definition and type hash (default: the installed package's ``.msg``
            files and type description hash, as rosbag2 records them, else the Jazzy
            typestore's); needed for types in neither.
        """
        if topic in self._conns:
            conn = self._conns[topic]
            if conn.msgtype != msgtype:
                raise BagError(f"{self.partial}: topic {topic} already has type "
                               f"{conn.msgtype}, not {msgtype}")
            return conn
        if qos_profiles is None:
            qos_profiles = contract_qos(topic) if topic in CONTRACT_TOPICS else []
        ts = typestore()
        if msgdef is None:
            # What rosbag2 records: the installed .msg files (else the typestore's text).
            msgdef = installed_msgdef(msgtype)
        if msgdef is None:
            if msgtype not in ts.types:
                raise BagError(f"message type {msgtype!r} of {topic} is not in the ROS 2 "
                               "Jazzy typestore; pass its definition")
            msgdef, _ = ts.generate_msgdef(msgtype, ros_version=2)
        if rihs01 is None:
            rihs01 = installed_type_hash(msgtype)
        if rihs01 is None:
            if msgtype not in ts.types:
                from rosbags.typesys import get_types_from_msg
                ts.register(get_types_from_msg(msgdef, msgtype))
            rihs01 = ts.hash_rihs01(msgtype)
        added = dict(msgdef=msgdef, rihs01=rihs01, offered_qos_profiles=list(qos_profiles))
        self._added.append((topic, msgtype, added))
        conn = self._conns[topic] = self._writer.add_connection(topic, msgtype, **added)
        self.counts[topic] = 0
        return conn

    def write(self, topic, t_ns, data):
        """Write one serialised (CDR) message received/logged at ``t_ns`` (int ns)."""
        if self._writer is None:
            raise BagError(f"{self.partial}: bag is not open")
        try:
            conn = self._conns[topic]
        except KeyError:
            raise BagError(f"topic {topic} was not added to {self.partial}") from None
        t_ns = int(t_ns)
        if self._full(t_ns):
            self._next_file()
            conn = self._conns[topic]
        if self._file_start is None:
            self._file_start = t_ns
        self._writer.write(conn, t_ns, bytes(data))
        self.counts[topic] += 1

    def _full(self, t_ns):
        """Whether a message logged at ``t_ns`` starts the next file (``max_*``)."""
        if self._file_start is None:
            return False
        storage = self._writer.storage
        return bool((self.max_ns and t_ns - self._file_start >= self.max_ns) or (
            self.max_bytes and storage.bio.tell() + storage.chunk.bio.tell() >= self.max_bytes))

    def _next_file(self):
        """Close the open file (complete, with its summary) and open the next one."""
        self._done_files.append(self._close_file())
        self._writer = self._file_writer(len(self._done_files))
        self._conns = {topic: self._writer.add_connection(topic, msgtype, **added)
                       for topic, msgtype, added in self._added}
        self._file_start = None

    def _close_file(self):
        """Close the open file; its rosbag2 metadata (what its 'rosbag2' record holds)."""
        writer, self._writer = self._writer, None
        if self._file_start is None:
            # An empty file starts at 0 (rosbags would write the 'no message yet' sentinel).
            writer.min_timestamp = writer.max_timestamp = 0
            writer.storage.message_start_time = writer.storage.message_end_time = 0
        storage = writer.storage
        writer.close()
        shutil.rmtree(writer.path)        # rosbags' metadata.yaml of this file alone
        return storage.bag_metadata

    def write_msg(self, topic, t_ns, msg):
        """Serialise a rosbags message object with the Jazzy typestore and write it."""
        conn = self._conns[topic]
        self.write(topic, t_ns, typestore().serialize_cdr(msg, conn.msgtype))

    def close(self):
        """Finish the MCAP and metadata.yaml, then move the bag into place; returns its path."""
        if self._writer is None:
            return self.out
        files = [*self._done_files, self._close_file()]
        # metadata.yaml as rosbag2's MetadataIo::write_metadata writes it (rosbags wrote its
        # own layout with ros_distro 'rosbags'): the mapping of the MCAP 'rosbag2' record,
        # of every file together.
        meta = self.partial / "metadata.yaml"
        tmp = meta.with_suffix(".yaml.tmp")
        tmp.write_text(to_yaml({"rosbag2_bagfile_information": _joined_metadata(files)}),
                       encoding="utf8")
        os.replace(tmp, meta)
        if self.out.exists():
            # force: the old bag goes only now that the new one is complete.
            old = self.out.with_name(self.out.name + ".old")
            if old.exists():
                shutil.rmtree(old)
            os.replace(self.out, old)
            os.replace(self.partial, self.out)
            shutil.rmtree(old)
        else:
            os.replace(self.partial, self.out)
        return self.out

    @property
    def files(self):
        """The names of the bag's files so far (``<bag>_0.mcap``, ...)."""
        return [f"{self.out.name}_{k}.mcap" for k in range(self._n_files)]

    def abort(self):
        """Drop the bag being written (the partial directory goes unless keep_partial)."""
        writer, self._writer = self._writer, None
        if writer is not None:
            try:
                writer.abort()
            except Exception:  # noqa: BLE001 - already failing; the cleanup must go on
                pass
        if not self.keep_partial and self.partial.exists():
            shutil.rmtree(self.partial, ignore_errors=True)


def _joined_metadata(files):
    """Join the rosbag2 metadata of a bag's files (in file order) into the bag's.

    The files listed, the counts summed, the bag spanning them all (empty files left out of
    the span).
    """
    if len(files) == 1:
        return files[0]
    out = dict(files[0])
    out["relative_file_paths"] = [p for f in files for p in f["relative_file_paths"]]
    out["files"] = [e for f in files for e in f["files"]]
    spans = [(e["starting_time"]["nanoseconds_since_epoch"], e["duration"]["nanoseconds"])
             for e in out["files"] if e["message_count"]]
    start = min((s for s, _ in spans), default=0)
    out["starting_time"] = {"nanoseconds_since_epoch": start}
    out["duration"] = {"nanoseconds": max((s + d for s, d in spans), default=0) - start}
    out["message_count"] = sum(int(f["message_count"]) for f in files)
    counts = {}
    for f in files:
        for entry in f["topics_with_message_count"]:
            name = entry["topic_metadata"]["name"]
            counts[name] = counts.get(name, 0) + int(entry["message_count"])
    out["topics_with_message_count"] = [
        {**entry, "message_count": counts[entry["topic_metadata"]["name"]]}
        for entry in files[-1]["topics_with_message_count"]]
    return jazzy_bag_metadata(out)


# --------------------------------------------------------------------- choosing topics
def topic_chooser(all_topics=False, topics=(), regex=None, types=(), exclude_topics=(),
                  exclude_regex=None, exclude_types=()):
    """``chosen(name, type) -> bool``, as rosbag2 chooses topics.

    A topic is taken when ``all_topics``, or when it is listed, its whole name matches
    ``regex`` or its type is listed; then it is left out when listed in ``exclude_topics``,
    its whole name matches ``exclude_regex`` or its type is in ``exclude_types``.
    ``re.error`` for a bad expression.
    """
    inc = re.compile(regex) if regex else None
    exc = re.compile(exclude_regex) if exclude_regex else None
    topics, types = set(topics or ()), set(types or ())
    dropped, dropped_types = set(exclude_topics or ()), set(exclude_types or ())

    def chosen(name, msgtype):
        taken = (all_topics or name in topics or msgtype in types
                 or bool(inc and inc.fullmatch(name)))
        return taken and not (name in dropped or msgtype in dropped_types
                              or (exc and exc.fullmatch(name)))
    return chosen


# -------------------------------------------------------------------------------- reading
@dataclass
class TopicStat:
    """One topic of a bag, as metadata.yaml lists it."""

    name: str
    type: str
    count: int
    serialization_format: str = "cdr"
    qos: list = field(default_factory=list)


@dataclass
class BagInfo:
    """What ``mirrorbot bag-info`` shows."""

    path: Path
    files: list
    size: int
    storage: str
    compression: str
    start_ns: int
    duration_ns: int
    message_count: int
    topics: list
    ros_distro: str = ""

    @property
    def end_ns(self):
        return self.start_ns + self.duration_ns


def _split_key(p):
    """Sort key of a bag's files: by their split index (``bag_2`` before ``bag_10``)."""
    head, _, k = p.stem.rpartition("_")
    return (head, int(k), p.name) if head and k.isdigit() else (p.stem, -1, p.name)


def _mcap_files(path):
    """The ``.mcap`` files of a directory, in split order."""
    return sorted((p for p in path.glob("*.mcap") if p.is_file()), key=_split_key)


def check_bag_dir(path):
    """Validate that ``path`` is a complete rosbag2 MCAP directory; returns it as a Path.

    Raises
    ------
    BagError
        Naming the file and what is wrong: missing directory, not a directory, no
        metadata.yaml, unreadable metadata, not MCAP storage, a missing or truncated
        ``.mcap`` file.
    """
    path = Path(path)
    if not path.exists():
        hint = ""
        if path.with_name(path.name + PARTIAL_SUFFIX).exists():
            hint = (f" (an unfinished recording is at {path}{PARTIAL_SUFFIX}; run "
                    f"'mirrorbot bag-repair {path}{PARTIAL_SUFFIX}')")
        raise BagError(f"{path}: no such bag directory{hint}")
    if not path.is_dir():
        raise BagError(f"{path}: not a rosbag2 directory (expected a directory holding "
                       "metadata.yaml and .mcap files)")
    meta = path / "metadata.yaml"
    if not meta.is_file():
        if _mcap_files(path):
            raise BagError(f"{meta}: missing; the recording was cut short; run "
                           f"'mirrorbot bag-repair {path}' to rewrite it whole")
        raise BagError(f"{path}: not a rosbag2 directory (no metadata.yaml, no .mcap file)")
    info = _read_metadata(meta)
    if info.get("storage_identifier") != "mcap":
        raise BagError(f"{meta}: storage_identifier is {info.get('storage_identifier')!r}; "
                       "expected 'mcap'")
    for rel in info.get("relative_file_paths") or []:
        f = path / rel
        if not f.is_file():
            raise BagError(f"{f}: listed in metadata.yaml but missing")
        _check_mcap_file(f)
    return path


def read_options_yaml(path, where):
    """The YAML document of a user's options file (QoS overrides, convert options).

    ValueError, one line starting with ``where``, when it cannot be read or is not YAML.
    """
    try:
        return yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise ValueError(f"{where}: cannot read it ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise ValueError(f"{where}: not YAML ({str(exc).splitlines()[0]})") from None


def _read_metadata(meta):
    try:
        doc = yaml.safe_load(meta.read_text(encoding="utf8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise BagError(f"{meta}: not readable as rosbag2 metadata YAML ({exc})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("rosbag2_bagfile_information"),
                                                   dict):
        raise BagError(f"{meta}: not rosbag2 metadata (no 'rosbag2_bagfile_information' map)")
    info = doc["rosbag2_bagfile_information"]
    for key in ("version", "storage_identifier", "relative_file_paths",
                "topics_with_message_count"):
        if key not in info:
            raise BagError(f"{meta}: rosbag2 metadata lacks the key {key!r}")
    return info


def _check_mcap_file(f):
    size = f.stat().st_size
    with f.open("rb") as fh:
        head = fh.read(8)
        if head != _MCAP_MAGIC:
            raise BagError(f"{f}: not an MCAP file (bad magic {head[:8]!r})")
        fh.seek(max(0, size - 8))
        tail = fh.read(8)
    if size < 16 or tail != _MCAP_MAGIC:
        raise BagError(f"{f}: truncated MCAP file (no footer; {size} bytes); run "
                       f"'mirrorbot bag-repair {f.parent}' to recover its complete chunks")


def bag_info(path):
    """Topics, types, counts, duration, size, storage and compression of a bag.

    Returns
    -------
    BagInfo
    """
    from rosbags.rosbag2.metadata import parse_qos

    path = check_bag_dir(path)
    meta = path / "metadata.yaml"
    info = _read_metadata(meta)
    files = [path / rel for rel in info["relative_file_paths"]]
    topics = []
    for entry in info["topics_with_message_count"]:
        tm = entry["topic_metadata"]
        try:
            qos = parse_qos(tm.get("offered_qos_profiles") or [])
        except Exception as exc:  # noqa: BLE001 - any malformed profile is a metadata fault
            raise BagError(f"{meta}: bad offered_qos_profiles of {tm.get('name')}: {exc}") \
                from None
        topics.append(TopicStat(tm["name"], tm["type"], int(entry["message_count"]),
                                tm.get("serialization_format", "cdr"), qos))
    comp = _chunk_compression(files[0]) if files else ""
    mode = info.get("compression_mode") or ""
    compression = (f"{info.get('compression_format')} ({mode})" if mode
                   else (f"{comp} (mcap chunks)" if comp else "none"))
    return BagInfo(path=path, files=files, size=sum(f.stat().st_size for f in files),
                   storage=info["storage_identifier"], compression=compression,
                   start_ns=int(info["starting_time"]["nanoseconds_since_epoch"]),
                   duration_ns=int(info["duration"]["nanoseconds"]),
                   message_count=int(info["message_count"]), topics=topics,
                   ros_distro=str(info.get("ros_distro") or ""))


def _chunk_compression(f):
    """Compression of the first chunk of an MCAP file ('' if none)."""
    with f.open("rb") as fh:
        fh.seek(8)
        while True:
            head = fh.read(9)
            if len(head) < 9:
                return ""
            op, length = head[0], struct.unpack("<Q", head[1:])[0]
            if op == 0x06:  # Chunk: start, end, uncompressed size, crc, compression
                body = fh.read(32)
                (n,) = struct.unpack("<I", body[28:32])
                return fh.read(n).decode()
            if op in (0x0F, 0x02):  # DataEnd / Footer: no chunks
                return ""
            fh.seek(length, 1)


def _fmt_ns(ns):
    s = ns / 1e9
    return f"{s:.9f}s" if s < 60 else f"{s:.3f}s ({s / 3600:.2f} h)" if s >= 3600 else f"{s:.3f}s"


def _fmt_size(n):
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024


def format_info(info):
    """The bag-info text, laid out like ``ros2 bag info``."""
    width = max([len(t.name) for t in info.topics] + [1])
    tw = max([len(t.type) for t in info.topics] + [1])
    start = time.strftime("%b %d %Y %H:%M:%S", time.gmtime(info.start_ns // 10**9))
    end = time.strftime("%b %d %Y %H:%M:%S", time.gmtime(info.end_ns // 10**9))
    lines = [
        # one file per line, as ros2 bag info lists a split bag's
        "Files:             " + "\n                   ".join(f.name for f in info.files),
        f"Bag size:          {_fmt_size(info.size)}",
        f"Storage id:        {info.storage}",
        f"ROS Distro:        {info.ros_distro}",
        f"Duration:          {_fmt_ns(info.duration_ns)}",
        f"Start:             {start}.{info.start_ns % 10**9:09d} "
        f"({info.start_ns // 10**9}.{info.start_ns % 10**9:09d})",
        f"End:               {end}.{info.end_ns % 10**9:09d} "
        f"({info.end_ns // 10**9}.{info.end_ns % 10**9:09d})",
        f"Messages:          {info.message_count}",
        f"Compression:       {info.compression}",
        "Topic information: " + ("" if info.topics else "(none)"),
    ]
    for i, t in enumerate(info.topics):
        pre = "Topic information: " if i == 0 else " " * 19
        qos = ", ".join(qos_summary(q) for q in t.qos) or "-"
        row = (f"Topic: {t.name:<{width}} | Type: {t.type:<{tw}} | Count: {t.count:>8} | "
               f"Serialization Format: {t.serialization_format} | QoS: {qos}")
        if i == 0:
            lines[-1] = pre + row
        else:
            lines.append(pre + row)
    return "\n".join(lines)


def iter_raw(path, topics=None, start_ns=None, stop_ns=None):
    """Yield ``(topic, msgtype, t_ns, cdr_bytes)`` of a bag in log-time order.

    Parameters
    ----------
    path : str or Path
        Bag directory.
    topics : iterable of str, optional
        Only these topics (all by default).
    start_ns, stop_ns : int, optional
        Log-time window ``[start, stop)``.
    """
    from rosbags.rosbag2 import Reader

    path = check_bag_dir(path)
    try:
        with Reader(path) as reader:
            conns = [c for c in reader.connections if topics is None or c.topic in topics]
            if not conns:
                return
            for conn, t_ns, raw in reader.messages(conns, start=start_ns, stop=stop_ns):
                yield conn.topic, conn.msgtype, t_ns, raw
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - name the bag in whatever rosbags raised
        raise BagError(f"{path}: cannot read the bag: {exc}") from exc


def deserialize(raw, msgtype):
    """CDR bytes -> rosbags message object (same field names as the rclpy message)."""
    return typestore().deserialize_cdr(raw, msgtype)


def read_messages(path, topics=None):
    """List of ``(topic, t_ns, message)`` (deserialised), in log-time order."""
    return [(t, ns, deserialize(raw, ty)) for t, ty, ns, raw in iter_raw(path, topics)]


# --------------------------------------------------------------------------------- repair
def _the_mcap_files(path):
    """Return the ``.mcap`` files of a bag directory (split order), or ``[path]`` for one.

    BagError when there is none, or one is no MCAP file.
    """
    if not path.exists():
        raise BagError(f"{path}: no such bag directory or MCAP file")
    files = _mcap_files(path) if path.is_dir() else [path]
    if not files:
        raise BagError(f"{path}: not a rosbag2 MCAP directory (no .mcap file)")
    for f in files:
        with f.open("rb") as fh:
            if fh.read(8) != _MCAP_MAGIC:
                raise BagError(f"{f}: not an MCAP file (bad magic)")
    return files


def salvage(path):
    """Read whatever complete chunks an MCAP bag (possibly cut short) holds.

    Parameters
    ----------
    path : str or Path
        A bag directory (with or without metadata.yaml; one file or split into several)
        or one ``.mcap`` file.

    Returns
    -------
    channels : dict
        channel id -> (topic, msgtype, msgdef, encoding, qos list, topic_type_hash or '');
        one id per topic over all the files.
    messages : list of (channel id, log_time_ns, bytes)
    truncated : bool
        Whether a file ended before its footer.
    """
    channels, messages, truncated, ids = {}, [], False, {}
    for f in _the_mcap_files(Path(path)):
        file_channels, file_messages, cut = _salvage_file(f)
        truncated |= cut
        local = {}
        for cid, channel in file_channels.items():
            local[cid] = ids.setdefault(channel[0], len(ids) + 1)
            channels.setdefault(local[cid], channel)
        messages += [(local[cid], t, data) for cid, t, data in file_messages if cid in local]
    messages.sort(key=lambda m: m[1])
    return channels, messages, truncated


def _salvage_file(f):
    """:func:`salvage` of one ``.mcap`` file, its own channel ids."""
    from mcap.records import Channel, Chunk, DataEnd, Footer, Message, Schema
    from mcap.stream_reader import StreamReader, breakup_chunk
    from rosbags.rosbag2.metadata import parse_qos

    schemas, channels, messages = {}, {}, []
    truncated = True

    def take(rec):
        if isinstance(rec, Schema):
            schemas[rec.id] = rec
        elif isinstance(rec, Channel):
            sch = schemas.get(rec.schema_id)
            try:
                qos = parse_qos(rec.metadata.get("offered_qos_profiles", ""))
            except Exception:  # noqa: BLE001 - keep the messages even if QoS text is bad
                qos = []
            channels[rec.id] = (rec.topic, sch.name if sch else "", sch.data.decode()
                                if sch else "", rec.message_encoding, qos,
                                rec.metadata.get("topic_type_hash", ""))
        elif isinstance(rec, Message):
            messages.append((rec.channel_id, rec.log_time, bytes(rec.data)))

    with f.open("rb") as fh:
        reader = StreamReader(fh, emit_chunks=True, record_size_limit=1 << 30)
        try:
            for rec in reader.records:
                if isinstance(rec, Chunk):
                    # A chunk is all-or-nothing: decode it fully before taking any of it.
                    for sub in breakup_chunk(rec, validate_crc=True):
                        take(sub)
                elif isinstance(rec, (DataEnd, Footer)):
                    truncated = False
                    if isinstance(rec, Footer):
                        break
                else:
                    take(rec)
        except Exception:  # noqa: BLE001 - the cut: keep what was complete before it
            truncated = True
    return channels, messages, truncated


def repair(path, out=None, force=False):
    """Rewrite a bag cut short by a crash as a complete bag.

    Parameters
    ----------
    path : str or Path
        The damaged bag directory (e.g. ``<out>.partial`` left by a killed recorder).
    out : str or Path, optional
        Where to write the repaired bag: default ``path`` without ``.partial``, or ``path``
        itself (replaced once the new bag is complete).
    force : bool
        Replace an existing ``out`` other than ``path``.

    Returns
    -------
    out : Path
    n_messages : int
        Messages saved.
    truncated : bool
        Whether the input had been cut short.
    """
    path = Path(path)
    if path.is_dir() and path.name.endswith(PARTIAL_SUFFIX) and out is None:
        out = path.with_name(path.name[: -len(PARTIAL_SUFFIX)])
    elif not path.exists() and out is None:
        alt = path.with_name(path.name + PARTIAL_SUFFIX)
        if alt.is_dir():
            path, out = alt, path
    out = Path(out) if out is not None else path
    channels, messages, truncated = salvage(path)
    in_place = out.exists() and out.resolve() == path.resolve()
    # Everything salvaged is in memory; the new bag is built in its own work directory and
    # moved into place only when complete (replacing the source when repairing in place).
    with BagWriter(out, force=force or in_place,
                   work_dir=out.with_name(out.name + ".repairing")) as w:
        for cid in sorted(channels):
            topic, msgtype, msgdef, enc, qos, rihs01 = channels[cid]
            if enc != "cdr":
                raise BagError(f"{path}: channel {topic} is {enc!r} encoded; expected cdr")
            known = msgtype in typestore().types
            w.add_topic(topic, msgtype, qos, msgdef=None if known else msgdef,
                        rihs01=rihs01 or None)
        for cid, t_ns, data in messages:
            if cid in channels:
                w.write(channels[cid][0], t_ns, data)
    if not in_place and path.is_dir() and path.name.endswith(PARTIAL_SUFFIX):
        shutil.rmtree(path)
    return out, sum(w.counts.values()), truncated


# ---------------------------------------------------------------------- demonstrations
def load_demonstrations(bag_dir):
    """Training steps of a bag, paired as the online student pairs them.

    A step is the triple (``/teacher/pose``, ``/teacher/cmd_vel``, ``/teacher/behaviour``)
    with equal ``header.stamp`` (docs/DESIGN.md, pairing rule); steps are returned in stamp
    order; incomplete triples are dropped.

    Parameters
    ----------
    bag_dir : str or Path

    Returns
    -------
    dict of arrays, as ``mirrorbot_teacher.sequencer.demonstrations``
        ``pose`` (n, 3) float64 ``(X, Y, theta)``; ``action`` (n,) int64; ``word`` (n,)
        str; ``episode`` (n,) int64 (the number of ``/teacher/behaviour_done`` logged before
        the step's command; without that topic, a new run where the word changes);
        ``t`` (n,) int64 step within the run; ``teacher`` (n,) bool (all True: a bag holds
        what the teacher did); ``motor_changed`` (n,) bool (recomputed from the action
        sequence, as ``demonstrations()`` defines it); plus ``stamp_ns`` (n,) int64 and
        ``injected_before`` (n,) int64: the steps the teacher injected as recovery
        perturbations (markers ``ns = teacher_perturbation``) since the previous step. Those
        are left out, as the online student leaves them out.

    Raises
    ------
    BagError
        Bag missing/truncated/not a bag, a step topic missing or of the wrong type, or no
        complete step.
    """
    info = bag_info(bag_dir)
    _check_step_topics(info)
    from mirrorbot_student.online import INJECTED

    poses, actions, words, cmd_log, done_log = _read_steps(info)
    # A stop (all-zero twist) is no demonstrated action, so no training step.
    paired = np.array(sorted(s for s in set(poses) & set(actions) & set(words)
                             if actions[s] is not None), dtype=np.int64)
    injected = np.array([words[s] == INJECTED for s in paired], dtype=bool)
    stamps = paired[~injected]
    if stamps.size == 0:
        raise BagError(f"{info.path}: no complete training step (pose, cmd_vel and behaviour "
                       "marker with equal header.stamp)")
    action = np.array([actions[s] for s in stamps], dtype=np.int64)
    word = np.array([words[s] for s in stamps])
    episode = _episodes(word, np.array([cmd_log[s] for s in stamps], dtype=np.int64), done_log)
    first = np.r_[True, episode[1:] != episode[:-1]]
    start_idx = np.maximum.accumulate(np.where(first, np.arange(len(episode)), 0))
    return {"pose": np.array([poses[s] for s in stamps], dtype=np.float64).reshape(-1, 3),
            "action": action, "word": word, "episode": episode,
            "t": np.arange(len(episode)) - start_idx, "teacher": np.ones(len(episode), bool),
            "motor_changed": motor_changed(action), "stamp_ns": stamps,
            "injected_before": np.diff(np.r_[0, np.cumsum(injected)[~injected]]).astype(np.int64)}


def _check_step_topics(info):
    """BagError unless the bag has every step topic with the contract's type."""
    types = {t.name: t.type for t in info.topics}
    for topic, want in STEP_TOPICS.items():
        if topic not in types:
            raise BagError(f"{info.path}: has no {topic} topic; a demonstration bag needs "
                           f"{', '.join(STEP_TOPICS)}")
        if types[topic] != want:
            raise BagError(f"{info.path}: {topic} has type {types[topic]}, expected {want}")


def _read_steps(info):
    """The step topics by stamp: poses, actions, words, cmd_vel log times; the done log times.

    The very decoders the online student uses (``rosconv``), on the rosbags objects; a
    message they refuse is a BagError naming its topic.
    """
    from mirrorbot_ros import conv as rosconv
    from mirrorbot_student.online import INJECTED

    poses, actions, words, cmd_log, done_log = {}, {}, {}, {}, []
    for topic, msgtype, t_ns, raw in iter_raw(info.path, set(STEP_TOPICS) | {DONE_TOPIC}):
        if topic == DONE_TOPIC:
            done_log.append(t_ns)
            continue
        try:
            msg = deserialize(raw, msgtype)
            stamp = rosconv.stamp_to_ns(msg.header.stamp)
            if topic == "/teacher/pose":
                poses[stamp] = rosconv.pose_from_msg(msg)
            elif topic == "/teacher/cmd_vel":
                actions[stamp] = rosconv.twist_to_action(msg)
                cmd_log[stamp] = t_ns
            else:
                words[stamp] = INJECTED if rosconv.marker_injected(msg) else \
                    rosconv.marker_word(msg)
        except (ValueError, AssertionError, struct.error, IndexError) as exc:
            raise BagError(f"{info.path}: a {topic} message is not a valid {msgtype} of the "
                           f"topic contract: {exc}") from None
    return poses, actions, words, cmd_log, done_log


def _episodes(word, logged, done_log):
    """Each step's behaviour run (n,) int64, from the done log or, without it, the words."""
    if not done_log:
        return np.concatenate([[0], np.cumsum(word[1:] != word[:-1])]).astype(np.int64)
    # Behaviour runs as the teacher counted them: the ends announced before each command
    # (0-step behaviours included, so the numbers match the sequencer's episodes).
    return np.searchsorted(np.sort(np.array(done_log, dtype=np.int64)),
                           logged).astype(np.int64)


def motor_changed(action):
    """Whether each step's action differs from the previous step's (False for the first).

    The definition of ``mirrorbot_teacher.sequencer.demonstrations`` (the previous step in the
    stream, across behaviour boundaries too), so a bag trains exactly like the loop.
    """
    action = np.asarray(action)
    changed = np.zeros(action.shape, dtype=bool)
    changed[1:] = action[1:] != action[:-1]
    return changed
