# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""The topic contract: every topic and service of the MirrorBot graph, in one table.

Names are listed as they resolve in the default graph (one teacher robot in namespace
``/teacher``, one student in ``/student``).  The nodes create them *relative* to their
robot's namespace (``pose``, ``cmd_vel``, ``recognise`` ...), so ``-r __ns:=/s2`` moves a whole
robot; only :data:`GLOBAL` names stay absolute.  A student watches its teacher's topics under
its ``teacher`` parameter (default ``/teacher``).  :func:`qos_of` and :func:`row_of` find the
row of any namespaced name (``/lab/s7/pose`` is a student's ``pose``).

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
    QosSpec("control", "best_effort", "volatile", 10,
            "the lock-step loop's own readers (CONTROL_READERS): the loop repairs a loss itself "
            "(the sim re-publishes the poses after answer_timeout, the robot answers again), "
            "whereas a reliable reader delivers in order, so one lost sample held back every "
            "later pose until DDS repaired it: across a lossy link the loop stood still for "
            "minutes (docs/multihost.md). Reader side only: a best-effort reader matches the "
            "topic's reliable writer, so recorders and probes still get every sample"),
)}

#: The subscriptions that use the ``control`` profile instead of their topic's: (relative
#: topic name, the node that reads it with it). Each robot's node reads its own pose, the sim
#: each robot's command; every other reader of these topics keeps the topic's profile.
CONTROL_READERS = (("pose", "read by the robot's own node, teacher or student"),
                   ("cmd_vel", "read by the sim"))

POSE = "geometry_msgs/msg/PoseStamped"
TWIST = "geometry_msgs/msg/TwistStamped"
MARKER = "visualization_msgs/msg/Marker"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
STRING = "std_msgs/msg/String"
CLOCK = "rosgraph_msgs/msg/Clock"
IMAGE = "sensor_msgs/msg/Image"
TRIGGER = "std_srvs/srv/Trigger"
DIAGNOSTICS = "diagnostic_msgs/msg/DiagnosticArray"


#: The default namespaces of the two kinds of robot.
ROBOT_NS = {"teacher": "/teacher", "student": "/student"}
#: node -> its default namespace (``--ros-args -r __ns:=/s2`` moves it): the language node
#: speaks to its teacher, so it lives in the teacher's namespace.
NODE_NS = {"sim": "/", "teacher": "/teacher", "language": "/teacher", "student": "/student"}


#: ``Marker.ns`` of the behaviour markers: a teacher step it demonstrated, a teacher step that
#: was an injected recovery perturbation (its ``recovery`` parameter; the student learns
#: only demonstrated steps, online and from a bag), and the student's recognised word.
MARKER_NS = {"demonstrated": "teacher_behaviour", "injected": "teacher_perturbation",
             "recognition": "student_recognition"}


def node_fqn(node):
    """Return the fully qualified name of a node: ``student`` -> ``/student/student``.

    A name with a leading ``/`` is taken as one already.
    """
    if node.startswith("/"):
        return node
    ns = NODE_NS.get(node, "/").rstrip("/")
    return f"{ns}/{node}"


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

    @property
    def robot(self):
        """``'teacher'`` / ``'student'``: a name in that robot's namespace; None: global."""
        return _robot_of(self.name)

    @property
    def relative(self):
        """The name a node creates: relative to the robot's namespace, or the global name."""
        return _relative(self.name)


def _robot_of(name):
    for robot, ns in ROBOT_NS.items():
        if name.startswith(ns + "/"):
            return robot
    return None


def _relative(name):
    robot = _robot_of(name)
    return name[len(ROBOT_NS[robot]) + 1:] if robot else name


TOPICS = (
    Topic("/teacher/pose", POSE, "step", "sim", "teacher",
          "teacher's world pose, frame arena; header.stamp = sim time of the step"),
    Topic("/teacher/cmd_vel", TWIST, "step", "teacher", "teacher",
          "the teacher's action; header.stamp = stamp of the pose it answers"),
    Topic("/teacher/word", STRING, "latched", "language", "teacher",
          "the behaviour the teacher is told to perform"),
    Topic("/teacher/behaviour", MARKER, "step", "teacher", "teacher",
          "per answered pose: text = the word acted on, id = the teacher's episode number, "
          "ns = teacher_behaviour (a demonstration) or teacher_perturbation (an injected "
          "recovery perturbation: not learned)"),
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
#: The names that stay absolute however a node is namespaced (besides rclpy's own
#: ``/rosout`` and ``/parameter_events``): one clock, one arena, one diagnostics bus.
GLOBAL = tuple(t.name for t in TOPICS if t.robot is None)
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
    Service("/teacher/reset", TRIGGER, "sim", "the teacher's robot to a random start pose "
            "(the sim serves ``reset`` in every robot's namespace)"),
    Service("/student/reset", TRIGGER, "sim", "the student's robot to a random start pose"),
    Service("/student/recognise", "mirrorbot_interfaces/srv/Recognise", "student",
            "the word for the last N recognised steps (0 = the newest episode's), confidence"),
    Service("/student/save", TRIGGER, "student", "write the weights to out now (atomic); "
            "answers with the path"),
)
SERVICE = {s.name: s for s in SERVICES}

#: Actions: name -> (type, server, meaning)
ACTIONS = {
    "/student/perform": ("mirrorbot_interfaces/action/Perform", "student",
                         "perform a word (goal: word, step cap, network only): feedback per "
                         "step, result = success, steps, collisions, end reason, network "
                         "only; a new goal pre-empts, cancel stops at once"),
}


def row_of(name, table=None):
    """The contract row of a resolved name in any namespace (KeyError if it is none).

    ``/teacher/pose`` is its own row; ``/s2/pose`` or ``/lab/s7/activations/hidden`` is the
    row whose relative name ends the given name (the longest such, of either robot kind:
    the kinds that share a relative name share its type and QoS, a test checks).
    """
    table = TOPIC if table is None else table
    if name in table:
        return table[name]
    parts = name.strip("/").split("/")
    for i in range(1, len(parts)):
        rel = "/".join(parts[i:])
        for row in table.values():
            if _robot_of(row.name) and _relative(row.name) == rel:
                return row
    raise KeyError(f"{name!r} is not a name of the contract (mirrorbot_ros.contract)")


def qos_of(topic):
    """The ``QosSpec`` of a contract topic, in any namespace (KeyError names it otherwise)."""
    return QOS[row_of(topic).qos]


def in_namespace(name, ns):
    """The default-graph ``name`` moved to robot namespace ``ns`` (``/s2``): ``/s2/pose``."""
    robot = _robot_of(name)
    if robot is None:
        return name
    return f"{ns.rstrip('/')}/{_relative(name)}" if ns.strip("/") else f"/{_relative(name)}"


def loop_matched(ns=ROBOT_NS["student"], kind="student"):
    """The endpoints a robot's lock-step loop needs matched, both ways, before a step counts.

    The loop's topics are :data:`CONTROL_READERS`': the sim writes the robot's ``pose`` and
    reads its ``cmd_vel``, the robot's node (``kind`` in namespace ``ns``) the other way round.
    An answer sent before the sim's reader matched is lost, and a goal then counts a step the
    robot never took, so a driver waits for these (``Probe.wait_matched``'s form:
    ``{node: {"subscribers/s2/pose": 1, ...}}``, each end's own count of the other).
    """
    node, sim = node_fqn(f"{ns.rstrip('/')}/{kind}"), node_fqn("sim")
    want = {sim: {}, node: {}}
    for rel, _ in CONTROL_READERS:
        name = in_namespace(f"{ROBOT_NS[kind]}/{rel}", ns)
        writer = sim if TOPIC[f"{ROBOT_NS[kind]}/{rel}"].publisher == "sim" else node
        reader = node if writer == sim else sim
        want[writer][f"subscribers{name}"] = 1
        want[reader][f"publishers{name}"] = 1
    return want


def watching_matched(students, listeners=0, teacher=ROBOT_NS["teacher"], sim=True):
    """The endpoints matched once every student hears every step of the teacher it watches.

    ``students``: their namespaces (``["/s1", "/s2"]``).  Each student's readers of the
    :data:`STEP_TOPICS` and :data:`DONE_TOPIC` see the one writer; each step topic's writer
    (the sim, the teacher) sees every reader: the teacher's own loop reader, the students,
    and ``listeners`` more (a recorder, a probe) that read every step topic.  Until then a
    demonstration can reach some students and not others.  ``sim=False``: before the sim
    runs, only the teacher's topics, without the sim's loop reader of its ``cmd_vel``.
    """
    names = [n for n in (*STEP_TOPICS, DONE_TOPIC) if sim or TOPIC[n].publisher != "sim"]
    want = {node_fqn(f"{ns.rstrip('/')}/student"): {
        f"publishers{in_namespace(name, teacher)}": 1 for name in names}
        for ns in students}
    loop_readers = {rel for rel, _ in CONTROL_READERS} if sim else set()
    for name in (n for n in STEP_TOPICS if n in names):
        row = TOPIC[name]
        writer = node_fqn(row.publisher if row.publisher == "sim"
                          else f"{teacher.rstrip('/')}/{row.publisher}")
        n = len(students) + listeners + (row.relative in loop_readers)
        want.setdefault(writer, {})[f"subscribers{in_namespace(name, teacher)}"] = n
    return want


def merged(*wants):
    """One ``{node: {key: count}}`` of several, the larger count where two name one key."""
    out = {}
    for want in wants:
        for node, keys in want.items():
            mine = out.setdefault(node_fqn(node), {})
            for key, n in keys.items():
                mine[key] = max(n, mine.get(key, 0))
    return out


def markdown():
    """The contract as the markdown table of docs/DESIGN.md (a test keeps the two equal)."""
    rows = ["| topic (default graph) | node creates | type | QoS | publisher | meaning |",
            "|---|---|---|---|---|---|"]
    for t in TOPICS:
        q = QOS[t.qos]
        rows.append(f"| `{t.name}` | `{t.relative}` | {t.type} | {t.qos}: {q.reliability}, "
                    f"{q.durability}, depth {q.depth} | {t.publisher} | {t.meaning} |")
    c = QOS["control"]
    rows += ["", f"Readers with the `control` profile ({c.reliability}, {c.durability}, depth "
             f"{c.depth}) instead of the topic's: " + ", ".join(
                 f"`{name}` ({who})" for name, who in CONTROL_READERS) + "."]
    rows += ["", "| service / action (default graph) | node creates | type | server | meaning |",
             "|---|---|---|---|---|"]
    for s in SERVICES:
        rows.append(f"| `{s.name}` | `{_relative(s.name)}` | {s.type} | {s.server} | "
                    f"{s.meaning} |")
    for name, (typ, server, meaning) in ACTIONS.items():
        rows.append(f"| `{name}` (action) | `{_relative(name)}` | {typ} | {server} | "
                    f"{meaning} |")
    return "\n".join(rows)


if __name__ == "__main__":
    print(markdown())
