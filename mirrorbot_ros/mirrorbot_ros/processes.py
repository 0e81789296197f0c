# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""Node processes and a probe node: what ``ros2 launch`` and ``ros2 topic`` do for us here.

The PyPI Jazzy wheels have neither ``launch`` nor the ``ros2`` CLI, so the demo
(``scripts/demo_system.py``) and the DDS tests (``tests/test_nodes.py``) start every node
as its own OS process (``python -m mirrorbot_ros.cli NODE --ros-args -p k:=v ...``) in
its own process group, and talk to the running system through a :class:`Probe` node of
their own.  ``rclpy`` is imported only when a probe is made.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

__all__ = ["param_arg", "NodeProcesses", "Probe", "teacher_steps", "episode_answers",
           "AnswerPairing"]

CLI = (sys.executable, "-m", "mirrorbot_ros.cli")


def param_arg(value):
    """A parameter value as ``--ros-args -p name:=VALUE`` wants it (YAML)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(param_arg(x) for x in value) + "]"
    return str(value)


def teacher_steps(poses, cmds, markers):
    """Stamp-exact pairing of the teacher's messages into steps (the topic contract).

    Parameters
    ----------
    poses, cmds, markers : lists of ``/teacher/pose`` (PoseStamped), ``/teacher/cmd_vel``
        (TwistStamped) and ``/teacher/behaviour`` (Marker) messages as heard.

    Returns
    -------
    dict
        stamp ns -> ``(pose, action, word)`` for every step seen completely, in stamp order
        (stop commands, action None, are no steps).
    """
    from . import conv as rosconv

    P = {rosconv.stamp_to_ns(m.header.stamp): rosconv.pose_from_msg(m) for m in poses}
    C = {rosconv.stamp_to_ns(m.header.stamp): rosconv.twist_to_action(m) for m in cmds}
    W = {rosconv.stamp_to_ns(m.header.stamp): m.text for m in markers}
    return {k: (P[k], C[k], W[k]) for k in sorted(set(P) & set(C) & set(W)) if C[k] is not None}


def episode_answers(markers, answers):
    """``(teacher's word, student's answer)`` for every teacher episode the student answered.

    The student publishes one ``/student/recognised_behaviour`` answer per teacher episode, in
    order ('' for an episode it saw no step of): answer ``i`` is for episode number ``i + 1``,
    the id the teacher stamps on its ``/teacher/behaviour`` markers.  Pairing by that number
    (not by the order of ``/teacher/behaviour_done``) cannot be thrown out of step by one event
    lost in transit.
    """
    from . import conv as rosconv

    pair = AnswerPairing()      # the same rule as live, here without the student's steps
    for m in markers:
        pair.teacher_marker(rosconv.stamp_to_ns(m.header.stamp), m.id, m.text)
    placed = [(pair.answer(a.data), a.data) for a in answers]
    return [(p[1], said) for p, said in placed if said and p[1] is not None]


class AnswerPairing:
    """:func:`episode_answers` as the messages arrive, for a listener that may join late.

    Answer ``i`` of the student is for episode ``i + 1`` -- of the answers the student sent,
    and a listener that discovers the student late misses the first ones (seen under load:
    the '' the student sends at once for the episodes before its first, one list place out
    of step for every later line).  The student gives episode ``n``'s answer on the first
    step of episode ``n + 1``, the newest step it has recognised (``/student/recognition``
    is stamped with it): the first non-empty answer is placed by that step's episode, the
    later ones by count.  ROS-free: stamps in ns, the caller passes the fields.
    """

    def __init__(self, keep=5000):
        self.truth, self.episode_of = {}, {}   # episode -> word; step stamp -> episode
        self.keep = int(keep)
        self.newest = None                      # the newest step the student recognised
        self.heard, self.offset = 0, None       # answers heard; answers missed before them

    def teacher_marker(self, stamp_ns, episode, word):
        """A ``/teacher/behaviour`` marker (``episode`` = its id; 0 = unnumbered)."""
        if episode:
            self.truth.setdefault(int(episode), word)
            self.episode_of[int(stamp_ns)] = int(episode)
            while len(self.episode_of) > self.keep:
                self.episode_of.pop(next(iter(self.episode_of)))

    def recognised_step(self, stamp_ns):
        """A ``/student/recognition`` marker: the student has recognised this step."""
        self.newest = int(stamp_ns)

    def answer(self, word):
        """Place a ``/student/recognised_behaviour`` answer.

        Returns ``(episode, teacher's word or None)``, or None while not yet placed (the ''
        answers before the first word).
        """
        self.heard += 1
        if self.offset is None:
            if not word:
                return None
            after = self.episode_of.get(self.newest)      # the episode that ended this one
            self.offset = max(0, after - 1 - self.heard) if after else 0
        episode = self.heard + self.offset
        return episode, self.truth.get(episode)


class NodeProcesses:
    """Node processes of one ROS domain: started, logged, stopped together.

    Parameters
    ----------
    env : mapping
        Environment of every process (``ROS_DOMAIN_ID``, ``ROS_AUTOMATIC_DISCOVERY_RANGE``...).
    logdir : path
        ``<name>.log`` of every process (stdout and stderr) goes here.
    cwd : path, optional
        Working directory of the processes.
    """

    def __init__(self, env, logdir, cwd=None):
        self.env = dict(env)
        self.logdir = Path(logdir)
        self.logdir.mkdir(parents=True, exist_ok=True)
        self.cwd = cwd
        self.procs = {}
        self.running = set()        # started and not deliberately stopped

    def start(self, name, node=None, ns=None, remap=None, **params):
        """Start node ``node`` (default ``name``) with ROS parameters ``params``.

        ``ns``: the node's namespace (``-r __ns:=NS``), e.g. ``/s2`` for a classroom's student;
        ``remap``: ``{from: to}`` name remappings (``-r from:=to``).
        """
        cmd = [*CLI, node or name]
        if params or ns or remap:
            cmd.append("--ros-args")
            if ns:
                cmd += ["-r", f"__ns:={ns}"]
            for old, new in (remap or {}).items():
                cmd += ["-r", f"{old}:={new}"]
            for k, v in params.items():
                cmd += ["-p", f"{k}:={param_arg(v)}"]
        log = open(self.logdir / f"{name}.log", "w")
        self.running.add(name)
        # own process group: a SIGINT reaches the node and anything it starts
        self.procs[name] = subprocess.Popen(
            cmd, env=self.env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
            cwd=self.cwd
        )
        log.close()
        return self.procs[name]

    def run(self, *args, timeout=30):
        """Run one ``mirrorbot`` command to its end; the CompletedProcess (text output)."""
        return subprocess.run([*CLI, *args], env=self.env, capture_output=True, text=True,
                              timeout=timeout, cwd=self.cwd)

    def say(self, word, timeout=10):
        """``mirrorbot say WORD``: command the student."""
        return self.run("say", word, "--timeout", str(timeout), timeout=6 * timeout)

    def log(self, name):
        return (self.logdir / f"{name}.log").read_text(errors="replace")

    def wait_log(self, name, text, timeout):
        """Wait until ``text`` is in the log of ``name``; RuntimeError if it dies or times out."""
        end = time.monotonic() + timeout
        while text not in self.log(name):
            if self.procs[name].poll() is not None or time.monotonic() > end:
                raise RuntimeError(f"{name} did not log {text!r}:\n{self.log(name)[-2000:]}")
            time.sleep(0.2)

    def report(self):
        """Exit codes and log tails of every process, for failure messages."""
        return "\n".join(f"--- {name} (exit {p.poll()}):\n{self.log(name)[-1500:]}"
                         for name, p in self.procs.items())

    def alive(self, *names):
        return all(self.procs[n].poll() is None for n in names)

    def stop(self, name, sig=signal.SIGINT, timeout=15):
        """Stop ``name`` with ``sig`` (then SIGKILL after ``timeout`` s); its exit code."""
        p = self.procs[name]
        self.running.discard(name)
        if p.poll() is None:
            try:
                os.killpg(p.pid, sig)
                p.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(5)
            except ProcessLookupError:
                pass
        return p.returncode

    def stop_all(self, timeout=10):
        for name in list(self.procs):
            self.stop(name, timeout=timeout)


class Probe:
    """A ROS node of the caller's own (own context, the nodes' domain) to listen and talk.

    Parameters
    ----------
    domain_id : int
    name : str
    """

    def __init__(self, domain_id, name="probe"):
        import rclpy
        from .rosutil import LeanExecutor

        self.rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=int(domain_id))
        self.node = rclpy.create_node(name, context=self.ctx)
        # the nodes' own fast loop, so the probe keeps up with a lock-step system
        self.ex = LeanExecutor(self.node)
        self._clients = {}          # (service type, name) -> the probe's one client of it

    #: the probe's reader history: the contract's QoS otherwise.  A lock-step loop does not
    #: wait for a probe, and on a loaded 2-core machine its Python take rate falls behind the
    #: loop's; a reader history of the contract's 1000 steps then drops the oldest (seen in CI:
    #: 284 of ~700 teacher poses heard).  A probe measures, so it keeps all it is sent.
    LISTEN_DEPTH = 20_000

    def listen(self, msg_type, topic, qos=None):
        """Subscribe; the returned list fills with the messages as they are spun in.

        ``qos`` defaults to the topic's contract profile, for a reliable volatile stream with
        a :attr:`LISTEN_DEPTH`-deep reader history (matching is unchanged: depth is not a
        compatibility policy).
        """
        from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

        from .rosutil import deeper, topic_qos

        if qos is None:
            q = topic_qos(topic)
            # only the reliable, volatile streams (steps, events): a latched topic's or a
            # view's depth is its meaning ("the newest"), kept as it is
            stream = (q.reliability == ReliabilityPolicy.RELIABLE
                      and q.durability == DurabilityPolicy.VOLATILE)
            qos = deeper(q, self.LISTEN_DEPTH) if stream else q
        got = []
        self.node.create_subscription(msg_type, topic, got.append, qos)
        return got

    def publisher(self, msg_type, topic):
        from .rosutil import topic_qos

        return self.node.create_publisher(msg_type, topic, topic_qos(topic))

    def spin_until(self, pred, timeout, system=None):
        """Spin until ``pred()``; False on timeout.

        False at once, too, if a process of ``system`` (a :class:`NodeProcesses`) died.
        """
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.02)
            if pred():
                return True
            if system is not None and not system.alive(*system.running):
                return False
        return False

    def spin_for(self, seconds):
        self.spin_until(lambda: False, seconds)

    def set_param(self, node_name, name, value, timeout=10.0, resend=5.0):
        """Set one parameter of a running node; the ``SetParametersResult``.

        The request is sent again every ``resend`` s until one is answered: a service that
        is "ready" in the graph may not have matched this client's endpoints yet (a request,
        or its answer, sent before is lost), which across a lossy link takes seconds; setting
        a parameter twice to one value is harmless.

        Raises RuntimeError when the node's parameter service does not answer.
        """
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        from .contract import node_fqn

        request = SetParameters.Request(
            parameters=[Parameter(name, value=value).to_parameter_msg()])
        return self.call(SetParameters, f"{node_fqn(node_name)}/set_parameters", request,
                         timeout, resend).results[0]

    def client(self, srv_type, name):
        """The probe's one client of service ``name``, made on first use.

        A new client has new endpoints, which the server must match before a request and
        its answer get through: "ready" in the graph can come first, and what is sent in
        between is lost (a ``/student/save`` once got no answer in 10 s under the full
        suite's load).
        """
        if (srv_type, name) not in self._clients:
            self._clients[srv_type, name] = self.node.create_client(srv_type, name)
        return self._clients[srv_type, name]

    def call(self, srv_type, name, request, timeout=10.0, resend=None):
        """Call service ``name``; its response (RuntimeError when it does not answer).

        ``resend`` (s): send the request again that often until one is answered, for a
        service where a repeated request is harmless (see :meth:`set_param`); None: once.
        """
        cli = self.client(srv_type, name)
        if not self.spin_until(cli.service_is_ready, timeout):
            raise RuntimeError(f"{name} is not available")
        period = timeout if resend is None else resend
        end, futures = time.monotonic() + timeout, []
        while True:
            futures.append(cli.call_async(request))
            wait = max(min(period, end - time.monotonic()), 0.0)
            if self.spin_until(lambda: any(f.done() for f in futures), wait):
                return next(f for f in futures if f.done()).result()
            if resend is None or time.monotonic() >= end:
                raise RuntimeError(f"{name} did not answer in {timeout} s")

    def diagnostics(self):
        """``{node FQN: {key: value}}`` of the newest ``/diagnostics`` report of each node."""
        if not hasattr(self, "_diag"):
            from diagnostic_msgs.msg import DiagnosticArray

            self._diag = {}

            def take(msg):
                for st in msg.status:
                    self._diag[st.name] = {kv.key: kv.value for kv in st.values}
            self.node.create_subscription(DiagnosticArray, "/diagnostics", take, 100)
        return self._diag

    def wait_matched(self, want, timeout=60.0):
        """Spin until each node reports at least the matched endpoints of ``want``.

        ``want``: ``{node: {"subscribers/teacher/pose": 3, ...}}`` (the values of
        :class:`~mirrorbot_ros.health.Health`; a node by its FQN, or by its name in its
        default namespace, :func:`~mirrorbot_ros.contract.node_fqn`).  Raises
        AssertionError with what was seen on timeout.  Once a writer and its readers are
        matched, what it publishes reaches them all: the way to start a demonstration no
        reader may miss.
        """
        from .contract import node_fqn

        want = {node_fqn(node): keys for node, keys in want.items()}

        def met():
            diag = self.diagnostics()
            return all(int(diag.get(node, {}).get(key, 0)) >= n
                       for node, keys in want.items() for key, n in keys.items())
        if not self.spin_until(met, timeout):
            seen = {node: {k: self.diagnostics().get(node, {}).get(k) for k in keys}
                    for node, keys in want.items()}
            raise AssertionError(f"endpoints not matched after {timeout} s: want {want}, "
                                 f"seen {seen}")

    def close(self):
        self.ex.close()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.ctx)
