# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""The topic contract: every topic and service of the MirrorBot graph, in one table.

Plain data (no rclpy, rosbags or mcap import), so the nodes (through
:mod:`mirrorbot_ros.rosutil`, which turns the QoS rows into ``QoSProfile``), the
bag recorder, player and reader (:mod:`mirrorbot_ros.bagio`, which turns them
into rosbag2's offered QoS) and the tests read the same facts.  A test checks
that every topic a running node creates is listed here, with this type and QoS.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class QosSpec:
    """A QoS profile by its policies (history is always keep-last)."""

    name: str
    reliability: str     # 'reliable' | 'best_effort'
    durability: str      # 'volatile' | 'transient_local'
    depth: int
    why: str


#: The named profiles.  Why each is what it is:
QOS = {q.name: q for q in (
    QosSpec("step", "reliable", "volatile", 1000,
            "every step matters for training: no silent loss (a reliable writer overwrites "
            "what a slow reader has not acknowledged once its history is full, so the history "
            "holds a second of lock-step steps for a recorder that falls behind), no old "
            "steps for a late joiner"),
    QosSpec("latched", "reliable", "transient_local", 1,
            "state a late joiner must see at once; only the newest counts"),
    QosSpec("event", "reliable", "volatile", 10,
            "occasional events, only meaningful now; a few can queue up"),
    QosSpec("clock", "best_effort", "volatile", 10,
            "a lost tick is superseded by the next, as ROS 2 publishes /clock"),
    QosSpec("view", "best_effort", "volatile", 1,
            "live views: a viewer wants the newest frame, never a backlog"),
)}

POSE = "geometry_msgs/msg/PoseStamped"
TWIST = "geometry_msgs/msg/TwistStamped"
MARKER = "visualization_msgs/msg/Marker"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
STRING = "std_msgs/msg/String"
CLOCK = "rosgraph_msgs/msg/Clock"
IMAGE = "sensor_msgs/msg/Image"
TRIGGER = "std_srvs/srv/Trigger"
DIAGNOSTICS = "diagnostic_msgs/msg/DiagnosticArray"


@dataclass(frozen=True)
class Topic:
    """One row of the contract."""

    name: str
    type: str
    qos: str             # key of QOS
    publisher: str       # node (or tool) that publishes it
    # side: 'teacher': recorded by default (the demonstrations); 'student';
    # 'loop': the loop's own bookkeeping (record it with --topics)
    side: str
    meaning: str


TOPICS = (
    Topic("/teacher/pose", POSE, "step", "sim", "teacher",
          "teacher's world pose, frame arena; header.stamp = sim time of the step"),
    Topic("/teacher/cmd_vel", TWIST, "step", "teacher", "teacher",
          "the teacher's action; header.stamp = stamp of the pose it answers"),
    Topic("/teacher/word", STRING, "latched", "language", "teacher",
          "the behaviour the teacher is told to perform"),
    Topic("/teacher/behaviour", MARKER, "step", "teacher", "teacher",
          "per answered pose: text = the word acted on, id = the teacher's episode number"),
    Topic("/teacher/behaviour_done", STRING, "event", "teacher", "teacher",
          "the word of a behaviour that just ended"),
    Topic("/teacher/status", STRING, "latched", "teacher", "loop",
          "JSON: the teacher's id, episode, word and state (idle / running / ended) at every "
          "transition; the instructor follows it (docs/ros.md, the loop protocol)"),
    Topic("/arena/target", POSE, "latched", "sim", "teacher", "the table's pose"),
    Topic("/arena/markers", MARKER_ARRAY, "latched", "sim", "teacher",
          "walls, table, both robots"),
    Topic("/clock", CLOCK, "clock", "sim", "teacher", "sim time"),
    Topic("/student/pose", POSE, "step", "sim", "student", "student's world pose"),
    Topic("/student/cmd_vel", TWIST, "step", "student", "student",
          "the student's action, stamped with the pose it answers"),
    Topic("/student/instruction", STRING, "event", "user (mirrorbot say)", "student",
          "the word the student must perform"),
    Topic("/student/recognised_word", STRING, "step", "student", "student",
          "recognised word per observed teacher step"),
    Topic("/student/recognition", MARKER, "step", "student", "student",
          "recognised word, stamped with the teacher pose's stamp"),
    Topic("/student/recognised_behaviour", STRING, "event", "student", "student",
          "one recognised word per teacher episode"),
    Topic("/student/behaviour_done", STRING, "event", "student", "student",
          "JSON result of a performed behaviour"),
    Topic("/student/activations/hidden", IMAGE, "view", "student", "student",
          "hidden-area activation (mono8)"),
    Topic("/student/activations/som", IMAGE, "view", "student", "student",
          "SOM-area activation (mono8)"),
    Topic("/diagnostics", DIAGNOSTICS, "event", "every node", "loop",
          "once a second per node: messages taken, dropped by cause, steps, mode"),
)

#: name -> Topic
TOPIC = {t.name: t for t in TOPICS}
#: What `mirrorbot record` records by default: the demonstrations.
TEACHER_TOPICS = tuple(t.name for t in TOPICS if t.side == "teacher")
#: The three topics paired into one training step by equal header.stamp.
STEP_TOPICS = ("/teacher/pose", "/teacher/cmd_vel", "/teacher/behaviour")
#: Announces the end of a behaviour run (numbers the episodes of a bag).
DONE_TOPIC = "/teacher/behaviour_done"


@dataclass(frozen=True)
class Service:
    name: str
    type: str
    server: str
    meaning: str


SERVICES = (
    Service("/sim/reset_teacher", TRIGGER, "sim", "teacher to a random start pose"),
    Service("/sim/reset_student", TRIGGER, "sim", "student to a random start pose"),
    Service("/student/recognise", "mirrorbot_interfaces/srv/Recognise", "student",
            "the word for the last N recognised steps (0 = the newest episode's), confidence"),
    Service("/student/save", TRIGGER, "student", "write the weights to out now (atomic); "
            "answers with the path"),
)
SERVICE = {s.name: s for s in SERVICES}

#: Actions: name -> (type, server, meaning)
ACTIONS = {
    "/student/perform": ("mirrorbot_interfaces/action/Perform", "student",
                         "perform a word: feedback per step, result = success, steps, "
                         "collisions, end reason; a new goal pre-empts, cancel stops at once"),
}


def qos_of(topic):
    """The ``QosSpec`` of a contract topic (KeyError names the topic if it is not one)."""
    try:
        return QOS[TOPIC[topic].qos]
    except KeyError:
        raise KeyError(f"{topic!r} is not a topic of the contract "
                       f"(mirrorbot_ros.contract.TOPICS)") from None


def markdown():
    """The contract as the markdown table of docs/DESIGN.md (a test keeps the two equal)."""
    rows = ["| topic | type | QoS | publisher | meaning |", "|---|---|---|---|---|"]
    for t in TOPICS:
        q = QOS[t.qos]
        rows.append(f"| `{t.name}` | {t.type} | {t.qos}: {q.reliability}, {q.durability}, "
                    f"depth {q.depth} | {t.publisher} | {t.meaning} |")
    rows += ["", "| service / action | type | server | meaning |", "|---|---|---|---|"]
    for s in SERVICES:
        rows.append(f"| `{s.name}` | {s.type} | {s.server} | {s.meaning} |")
    for name, (typ, server, meaning) in ACTIONS.items():
        rows.append(f"| `{name}` (action) | {typ} | {server} | {meaning} |")
    return "\n".join(rows)


if __name__ == "__main__":
    print(markdown())
