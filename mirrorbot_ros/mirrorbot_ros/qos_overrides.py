# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""``--qos-profile-overrides-path FILE`` of ``mirrorbot record`` and ``mirrorbot play``.

The file is rosbag2's (``ros2 bag record/play --qos-profile-overrides-path``): a YAML
mapping of absolute topic names to QoS policies by their short keys, durations as
``{sec, nsec}``::

    /teacher/pose:
      reliability: best_effort
      durability: volatile
      history: keep_last
      depth: 100
      deadline: {sec: 0, nsec: 500000000}

The recorder subscribes to a listed topic with the override, the player publishes it with
the override (keyed by the recorded name, before ``--remap``). A policy the file leaves out
keeps the value the tool would have chosen (the recorder's adapted request, the player's
recorded offer), so one line changes one policy.
"""
from __future__ import annotations

#: The policies by kind: enums by their rclpy short keys (``_policy_class``), durations.
_ENUM_KEYS = ("history", "reliability", "durability", "liveliness")
_DURATION_KEYS = ("deadline", "lifespan", "liveliness_lease_duration")
_KEYS = (*_ENUM_KEYS, "depth", *_DURATION_KEYS, "avoid_ros_namespace_conventions")


def _policy_class(key):
    from rclpy import qos

    return {"history": qos.HistoryPolicy, "reliability": qos.ReliabilityPolicy,
            "durability": qos.DurabilityPolicy, "liveliness": qos.LivelinessPolicy}[key]


def _duration(value):
    """``{sec, nsec}`` (non-negative ints) as an rclpy Duration; ValueError otherwise."""
    from rclpy.duration import Duration

    if (not isinstance(value, dict) or set(value) != {"sec", "nsec"}
            or not all(type(v) is int and v >= 0 for v in value.values())):
        raise ValueError(f"{value!r}: expected {{sec: S, nsec: N}}, both integers >= 0")
    return Duration(seconds=value["sec"], nanoseconds=value["nsec"])


def _policy(key, value):
    """One policy's value as rclpy takes it; ValueError naming what was expected."""
    if key in _ENUM_KEYS:
        cls = _policy_class(key)
        allowed = [k for k in cls.short_keys() if k != "unknown"]
        if not isinstance(value, str) or value.lower() not in allowed:
            raise ValueError(f"{value!r}: expected one of {allowed}")
        return cls[value.upper()]
    if key in _DURATION_KEYS:
        return _duration(value)
    if key == "depth":
        if type(value) is not int or value < 0:
            raise ValueError(f"{value!r}: expected an integer >= 0")
        return value
    if key == "avoid_ros_namespace_conventions":
        if not isinstance(value, bool):
            raise ValueError(f"{value!r}: expected true or false")
        return value
    raise ValueError(f"unexpected key (expected {', '.join(_KEYS)})")


def _topic_policies(topic, policies):
    """The checked ``{policy: value}`` of one topic of the file."""
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.validate_full_topic_name import validate_full_topic_name

    try:
        validate_full_topic_name(str(topic))
    except InvalidTopicNameException:
        raise ValueError(f"{topic!r} is not an absolute topic name (e.g. /teacher/pose)") \
            from None
    if not isinstance(policies, dict) or not policies:
        raise ValueError(f"{topic}: expected a mapping of QoS policies, got {policies!r}")
    out = {}
    for key, value in policies.items():
        try:
            out[key] = _policy(key, value)
        except ValueError as exc:
            raise ValueError(f"{topic}: {key}: {exc}") from None
    return out


def load(path):
    """``{topic: {policy: rclpy value}}`` of an overrides file; ``{}`` when ``path`` is None.

    Raises ValueError, one line naming the file and what in it was wrong.
    """
    from mirrorbot_ros.bagio import read_options_yaml

    if path is None:
        return {}
    where = f"--qos-profile-overrides-path {path}"
    data = read_options_yaml(path, where)
    if not isinstance(data, dict) or not data:
        raise ValueError(f"{where}: expected a mapping of topic names to QoS policies")
    try:
        return {str(topic): _topic_policies(topic, policies) for topic, policies in data.items()}
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None


def apply(profile, policies):
    """A copy of rclpy ``profile`` with ``policies`` (one topic's entry of :func:`load`) set."""
    from rclpy.qos import QoSProfile

    if not policies:
        return profile
    kwargs = {key: getattr(profile, key) for key in _KEYS}
    kwargs.update(policies)
    return QoSProfile(**kwargs)


def describe(policies):
    """``reliability best_effort, depth 5`` for a log line."""
    def short(v):
        if hasattr(v, "nanoseconds"):
            return f"{v.nanoseconds / 1e9:g} s"
        return v.name.lower() if hasattr(v, "name") else v
    return ", ".join(f"{k} {short(v)}" for k, v in policies.items())
