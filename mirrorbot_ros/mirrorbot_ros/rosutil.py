# Copyright 2026 MirrorBot developers
# SPDX-License-Identifier: Apache-2.0
"""What every MirrorBot node shares: the named QoS profiles, parameter declaration, main().

The QoS profiles are the rclpy form of the topic contract
(:mod:`mirrorbot_ros.contract`); nodes, the bag recorder/player and the tests
import them from here so a subscriber always matches its publisher.

``run_node`` is the one ``main()`` of every node: it accepts the argument list
with or without the program name (the ``mirrorbot`` CLI passes it without,
``ros2 run`` leaves ``args=None`` so ``sys.argv`` is used), answers ``--help``
with the node's parameters without starting ROS, shuts down cleanly on SIGINT
and SIGTERM alike (:func:`install_signal_handlers`; the node's ``close()`` hook
runs before the node is destroyed and ROS shut down, e.g. the student's final
save), and returns an exit code.
"""
from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import rclpy
from rclpy.qos import (
    DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy,
)

from mirrorbot_ros.contract import QOS, TOPICS, qos_of


# ---------------------------------------------------------------- QoS profiles
def qos_profile(spec):
    """The rclpy ``QoSProfile`` of a :class:`mirrorbot_ros.contract.QosSpec`."""
    return QoSProfile(
        reliability=ReliabilityPolicy[spec.reliability.upper()],
        durability=DurabilityPolicy[spec.durability.upper()],
        history=HistoryPolicy.KEEP_LAST,
        depth=spec.depth,
    )


#: The contract's named profiles (why each is what it is: ``contract.QOS``).
STEP_QOS = qos_profile(QOS["step"])
LATCHED_QOS = qos_profile(QOS["latched"])
EVENT_QOS = qos_profile(QOS["event"])
CLOCK_QOS = qos_profile(QOS["clock"])
VIEW_QOS = qos_profile(QOS["view"])
#: The lock-step loop's own readers (``contract.CONTROL_READERS``).
CONTROL_QOS = qos_profile(QOS["control"])

#: topic -> QoSProfile of the topic contract (used by nodes, bags and tests alike).
TOPIC_QOS = {t.name: qos_profile(QOS[t.qos]) for t in TOPICS}


def deeper(profile, depth):
    """A copy of ``profile`` whose keep-last reader history holds at least ``depth`` messages.

    For a reader that must keep everything it is sent (a recorder, a test probe).  Depth is
    not a compatibility policy, so the copy matches every writer ``profile`` matches.
    """
    return QoSProfile(reliability=profile.reliability, durability=profile.durability,
                      history=HistoryPolicy.KEEP_LAST, depth=max(int(profile.depth), int(depth)))


def topic_qos(name):
    """The QoSProfile of a contract topic in any namespace (``/s2/pose``); KeyError if none."""
    return TOPIC_QOS.get(name) or qos_profile(qos_of(name))


def robot_ns(ns):
    """A robot namespace parameter as an absolute name (``s2`` -> ``/s2``).

    Raises ValueError for an empty name or one that is not a ROS name.
    """
    import re

    ns = "/" + str(ns).strip().strip("/")
    if ns == "/" or not re.fullmatch(r"(/[A-Za-z_][A-Za-z0-9_]*)+", ns):
        raise ValueError(f"{ns!r} is not a robot namespace: expected a ROS name such as "
                         "'/teacher' or 'lab/s7' (letters, digits, _, tokens not starting "
                         "with a digit)")
    return ns


# ---------------------------------------------------------------- parameters
#: Upper bounds of the rate (Hz) and duration (s) parameters: a timer of a faster rate is a
#: busy loop (1e308 Hz is a period of 0 ns) and a longer one overflows rclpy's int64
#: nanoseconds (1e308 s crashed the language node's reset timer); no setting needs more.
MAX_HZ = 1000.0
MAX_SECONDS = 3600.0


@dataclass(frozen=True)
class Param:
    """One ROS parameter of a node: name, default, description (shown by ``--help``).

    Its constraints (``choices``, a lower bound) are checked at start-up and on every change.
    """

    name: str
    default: Any
    description: str
    read_only: bool = False
    choices: Sequence[str] | None = None
    #: any type allowed (e.g. an optional list whose default is None = unset)
    dynamic: bool = False
    #: lower bound of a number (``low_open``: the bound itself is excluded)
    low: float | None = None
    low_open: bool = False
    #: upper bound of a number (inclusive)
    high: float | None = None
    #: a list value: ``choices`` apply to each of its items
    each: bool = False


#: The words naming the behaviours, the same parameter in the teacher, language and student.
VOCABULARY_PARAM = Param(
    "vocabulary", "", "the words naming go / pick / lift: a spec 'go=go,run;pick=pick,fetch;"
    "lift=lift,raise[@fixed|@alternate|@random[:seed]]' or a .yaml file (docs/synonyms.md); "
    "'' = each behaviour by its own name (the student: the vocabulary its weights were "
    "trained with)", read_only=True)


def vocabulary_from_param(text):
    """Return the :class:`~mirrorbot_student.vocabulary.Vocabulary` of a parameter value.

    None for ''; ValueError (one line) for a bad spec, file or uncodable word.
    """
    if not str(text).strip():
        return None
    from mirrorbot_student.vocabulary import Vocabulary, VocabularyError

    try:
        return Vocabulary.parse(text)
    except VocabularyError as exc:
        raise ValueError(f"parameter vocabulary: {exc}") from None


def declare_params(node, params):
    """Declare ``params`` on ``node`` with descriptors; return ``{name: value}``.

    Values may come from ``--ros-args -p`` or ``--params-file``; a value outside its
    constraints raises ``ValueError`` naming the parameter.
    """
    from rcl_interfaces.msg import ParameterDescriptor
    from rclpy.exceptions import InvalidParameterTypeException

    values = {}
    for p in params:
        try:
            value = node.declare_parameter(
                p.name, p.default, ParameterDescriptor(
                    description=p.description + _constraint_text(p), read_only=p.read_only,
                    dynamic_typing=p.dynamic)).value
        except InvalidParameterTypeException as exc:
            given = getattr(exc, "args", [""])[0]
            raise ValueError(f"parameter {p.name} has the wrong type: expected "
                             f"{type(p.default).__name__} like the default {p.default!r} "
                             f"({str(given).split(':')[0]})") from None
        check_choice(p, value)
        values[p.name] = value
    return values


def _constraint_text(p):
    if p.choices:
        return f" ({'each ' if p.each else ''}one of: {', '.join(p.choices)})"
    if p.low is not None and p.high is not None:
        return f" (in {'(' if p.low_open else '['}{p.low}, {p.high}])"
    if p.low is not None:
        return f" ({'>' if p.low_open else '>='} {p.low})"
    if p.high is not None:
        return f" (<= {p.high})"
    return ""


def check_choice(param, value):
    """Raise ``ValueError`` if ``value`` breaks ``param``'s constraints (one line, naming it)."""
    items = value if isinstance(value, (list, tuple)) else [value]
    if any(isinstance(v, float) and not math.isfinite(v) for v in items):
        # NaN passes every comparison and inf makes a rate a busy loop: never a setting
        raise ValueError(f"parameter {param.name}={value!r} is not valid: expected a finite "
                         "number")
    if param.choices and param.each:
        bad = [v for v in items if v not in param.choices]
        if bad or not isinstance(value, (list, tuple)):
            raise ValueError(f"parameter {param.name}={value!r} is not valid: expected a list "
                             f"of {list(param.choices)}")
    elif param.choices and value not in param.choices:
        raise ValueError(
            f"parameter {param.name}={value!r} is not valid: expected one of "
            f"{list(param.choices)}")
    if param.low is not None:
        bad = value is None or isinstance(value, (str, bool)) or (
            value <= param.low if param.low_open else value < param.low)
        if bad:
            op = ">" if param.low_open else ">="
            raise ValueError(f"parameter {param.name}={value!r} is not valid: expected a number "
                             f"{op} {param.low}")
    if param.high is not None:
        if value is None or isinstance(value, (str, bool)) or value > param.high:
            raise ValueError(f"parameter {param.name}={value!r} is not valid: expected a number "
                             f"<= {param.high}")


def param_callback(params, apply, check=None):
    """An ``add_on_set_parameters_callback`` callback: check every value, then apply each.

    Every value is checked against its :class:`Param` constraints first, and by
    ``check(name, value)`` if given (a ValueError refuses the whole set with its text as the
    reason; all or none are applied), then ``apply(name, value)`` runs for each.  Read-only
    parameters never get here: rclpy refuses them ("Trying to set a read-only parameter").
    """
    from rcl_interfaces.msg import SetParametersResult

    specs = {p.name: p for p in params}

    def on_set(changes):
        for prm in changes:
            try:
                if prm.name in specs:
                    check_choice(specs[prm.name], prm.value)
                if check is not None:
                    check(prm.name, prm.value)
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        for prm in changes:
            apply(prm.name, prm.value)
        return SetParametersResult(successful=True)

    return on_set


def steady_timer(node, period, callback):
    """A timer on the steady clock: it runs whatever the node's clock does.

    With ``use_sim_time`` a timer on the node's clock stalls while /clock does; the sim, whose
    steps *make* the clock, would never step again.
    """
    from rclpy.clock import Clock, ClockType

    return node.create_timer(period, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))


class CauseLog:
    """Warnings throttled per cause, each with its running count.

    ``warn(cause, text)`` counts every occurrence of ``cause`` and logs
    ``"text [cause: N so far]"`` at most once per ``period`` seconds per cause (each
    cause has its own child logger, so ``throttle_duration_sec`` of one cause never
    swallows another's; the cheap time check first keeps a flood of one cause cheap).
    """

    def __init__(self, logger, period=1.0):
        import time

        self.logger, self.period, self._clock = logger, float(period), time.monotonic
        self.counts, self._at, self._loggers = {}, {}, {}

    def warn(self, cause, text, level="warning"):
        n = self.counts[cause] = self.counts.get(cause, 0) + 1
        now = self._clock()
        if now - self._at.get(cause, -float("inf")) < self.period:
            return n
        self._at[cause] = now
        log = self._loggers.get(cause)
        if log is None:
            log = self._loggers[cause] = self.logger.get_child(cause)
        getattr(log, level)(f"{text} [{cause}: {n} so far]",
                            throttle_duration_sec=self.period)
        return n


def request_stop():
    """Ask the node's spin loop to end cleanly (as SIGINT would), e.g. when its work is done."""
    if _STOP["lean"]:
        _STOP["requested"] = True
    else:
        raise KeyboardInterrupt


def help_text(prog, summary, params):
    """The ``--help`` text of a node: its summary and parameters with defaults."""
    lines = [f"usage: {prog} [--ros-args [-p NAME:=VALUE ...] [--params-file FILE]]", "", summary,
             "", "parameters:"]
    for p in params:
        extra = _constraint_text(p) + (" [read-only: fixed at start-up]" if p.read_only else "")
        lines.append(f"  {p.name} (default {p.default!r}){extra}")
        lines.append(f"      {p.description}")
    return "\n".join(lines)


# ---------------------------------------------------------------- main()
def normalise_argv(args, prog):
    """``sys.argv`` when ``args`` is None, else ``[prog] + args`` (the CLI strips the name)."""
    if args is None:
        return list(sys.argv)
    return [prog] + [str(a) for a in args]


class LeanExecutor:
    """Spins one node with a fast path for its subscriptions.

    rclpy's ``SingleThreadedExecutor`` rebuilds a wait set over every entity and
    wraps each callback in a task on every ``spin_once``; at lock-step rates that
    overhead dominates (a two-process ping-pong runs about twice as fast with this
    loop).  Here one wait set holds the node's subscriptions, timers, services and
    clients; ready subscriptions are drained directly (``take_message`` and the
    callback), and everything else (timers, parameter services, clients, QoS
    events) is handed to an inner ``SingleThreadedExecutor`` via ``spin_once(0)``
    whenever it is ready, and at least every ``service_period`` seconds.

    A subscription callback that raises is logged with its traceback and the node
    goes on: no single bad message kills a node.

    ``MIRRORBOT_EXECUTOR=single`` uses the plain ``SingleThreadedExecutor``
    instead.  (rclpy's experimental C++ ``EventsExecutor`` of Jazzy was tried as
    well: here it neither delivered the lock-step traffic nor stopped on
    SIGINT/SIGTERM.)
    """

    def __init__(self, node, idle_timeout=0.1, service_period=0.05, drain=50):
        import rclpy.executors

        self.node = node
        self.idle_timeout = float(idle_timeout)
        self.service_period = float(service_period)
        self.drain = int(drain)
        self.inner = rclpy.executors.SingleThreadedExecutor(context=node.context)
        self.inner.add_node(node)

    def _call(self, sub, msg):
        try:
            sub.callback(msg)
        except Exception as exc:  # keep the node alive; say what happened
            if not self.node.context.ok():
                return  # shutting down: a publish on the closed context
            import traceback

            self.node.get_logger().error(
                f"callback of {sub.topic_name} failed: {exc!r}\n{traceback.format_exc()}")

    def spin_once(self, timeout_sec=None):
        """Wait at most ``timeout_sec`` (default ``idle_timeout``) and handle what is ready."""
        import time

        node, ctx = self.node, self.node.context
        subs, timers = list(node.subscriptions), list(node.timers)  # (generators)
        services, clients = list(node.services), list(node.clients)
        waitables = list(node.waitables)   # action servers and clients
        key = (tuple(map(id, subs)), tuple(map(id, timers)), tuple(map(id, services)),
               tuple(map(id, clients)), tuple(map(id, waitables)))
        if key != getattr(self, "_key", None):
            self._rebuild(key, subs, timers, services, clients, waitables, ctx)
        ws = self._ws
        ws.clear_entities()
        for _, h in self._hot:
            ws.add_subscription(h)
        for t in timers:
            ws.add_timer(t.handle)
        for srv in services:
            ws.add_service(srv.handle)
        for cli in clients:
            ws.add_client(cli.handle)
        for w in waitables:
            w.add_to_wait_set(ws)
        timeout = self.idle_timeout if timeout_sec is None else timeout_sec
        ws.wait(int(timeout * 1e9))
        if not ctx.ok():
            return
        ready = ws.get_ready_entities("subscription")
        others = (ws.get_ready_entities("timer") or ws.get_ready_entities("service")
                  or ws.get_ready_entities("client") or any(w.is_ready(ws) for w in waitables))
        if ready:
            ready = set(ready)
            for sub, h in self._hot:
                if h.pointer not in ready:
                    continue
                for _ in range(self.drain):
                    info = h.take_message(sub.msg_type, sub.raw)
                    if info is None:
                        break
                    self._call(sub, info[0])
        now = time.monotonic()
        if others or now - getattr(self, "_last_service", 0.0) >= self.service_period:
            self._last_service = now
            try:
                self.inner.spin_once(timeout_sec=0)
            except Exception as exc:  # a failing service/timer/action callback: log, go on
                if not ctx.ok():
                    return
                import traceback

                self.node.get_logger().error(
                    f"callback failed: {exc!r}\n{traceback.format_exc()}")

    def _rebuild(self, key, subs, timers, services, clients, waitables, ctx):
        """Entities changed: hold the new handles while they stay, and size the wait set for them.

        Entering a handle keeps it valid while it sits in the wait set.
        """
        import contextlib

        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

        self.close()
        self._key = key
        self._stack = contextlib.ExitStack()
        for e in subs + timers + services + clients:
            self._stack.enter_context(e.handle)
        for w in waitables:
            self._stack.enter_context(w)
        self._stack.enter_context(ctx.handle)
        n = [len(subs), 0, len(timers), len(clients), len(services), 0]
        for w in waitables:
            e = w.get_num_entities()
            for i, k in enumerate((e.num_subscriptions, e.num_guard_conditions, e.num_timers,
                                   e.num_clients, e.num_services, e.num_events)):
                n[i] += k
        self._ws = _rclpy.WaitSet(*n, ctx.handle)
        self._hot = [(sub, sub.handle) for sub in subs]

    def close(self):
        """Release the entity handles held between iterations."""
        stack = getattr(self, "_stack", None)
        if stack is not None:
            stack.close()
        self._stack, self._key = None, None

    def spin(self):
        from rclpy.executors import ExternalShutdownException

        ctx = self.node.context
        _STOP["lean"] = True
        try:
            while ctx.ok() and not _STOP["requested"]:
                self.spin_once()
        finally:
            self.close()
        if _STOP["requested"]:
            raise KeyboardInterrupt
        raise ExternalShutdownException()


def make_executor(node):
    """The executor a node spins on (see :class:`LeanExecutor`)."""
    import rclpy.executors

    kind = os.environ.get("MIRRORBOT_EXECUTOR", "lean").lower()
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        ex = EventsExecutor()
    elif kind == "single":
        ex = rclpy.executors.SingleThreadedExecutor()
    else:
        return LeanExecutor(node)
    ex.add_node(node)
    return ex


def use_fast_publication():
    """Fast DDS publishes synchronously (in the caller's thread) unless told otherwise.

    rmw_fastrtps' default asynchronous mode hands every sample to a sender thread;
    for the lock-step ping-pong of small messages the synchronous mode measured
    about 1.8x the round trips per second (2365 vs 1332 on the shared 2-core
    machine).  ``RMW_FASTRTPS_PUBLICATION_MODE`` set by the user wins.
    """
    os.environ.setdefault("RMW_FASTRTPS_PUBLICATION_MODE", "SYNCHRONOUS")


#: Signal state: the lean loop polls "requested"; other executors get a KeyboardInterrupt.
_STOP = {"requested": False, "lean": False}


def _on_signal(signum, frame):
    """SIGINT/SIGTERM: ask the spin loop to stop (twice, or outside the loop: interrupt now)."""
    if _STOP["lean"] and not _STOP["requested"]:
        _STOP["requested"] = True
        return
    raise KeyboardInterrupt


def install_signal_handlers():
    """SIGINT and SIGTERM both stop the node cleanly, with its ROS context still valid.

    rclpy's own handlers would shut the context down at once, so the node's
    ``close()`` could no longer publish or log; ours only end the spin loop.
    """
    import signal

    signal.signal(signal.SIGINT, _on_signal)
    signal.signal(signal.SIGTERM, _on_signal)


def init_with_stop_flag():
    """``rclpy.init`` for a tool that polls its own stop flag (the bag recorder and player).

    rclpy's signal handlers are left out, so the ROS context stays valid after SIGINT or
    SIGTERM (the tool can still flush, close and publish); both signals only set
    ``flag["flag"] = True`` in the returned dict.
    """
    import signal

    import rclpy
    from rclpy.signals import SignalHandlerOptions

    flag = {"flag": False}

    def on_signal(signum, _frame):
        flag["flag"] = True

    rclpy.init(args=None, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    return flag


def user_args(argv):
    """``argv`` without the ROS arguments.

    Raises ``ValueError`` with one clear line when the ROS arguments themselves are bad (an
    unreadable ``--params-file``, a malformed ``-p``).
    """
    import re

    from rclpy.utilities import remove_ros_args

    try:
        return remove_ros_args(argv)
    except rclpy._rclpy_pybind11.RCLInvalidROSArgsError as exc:
        text = re.sub(r",? at /\S+:\d+", "", str(exc))
        text = text.replace("Failed to parse ROS arguments: ", "")
        raise ValueError(f"bad ROS arguments: {text} (expected --ros-args -p NAME:=VALUE or "
                         "--params-file FILE with a YAML mapping node: ros__parameters: ...)"
                         ) from None


def run_node(make_node: Callable[[], Any], args=None, *, prog, summary, params) -> int:
    """Start ROS, build the node, spin until SIGINT/SIGTERM, clean up; return the exit code.

    Parameters
    ----------
    make_node : callable
        Builds the node (called after ``rclpy.init``). If the node has a
        ``close()`` method it runs before ``destroy_node()`` (final save, stop
        the robot ...).
    args : list of str or None
        Command-line arguments, with or without the program name.
    prog, summary, params
        For ``--help``.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException

    RCLError = rclpy._rclpy_pybind11.RCLError

    argv = normalise_argv(args, prog)
    try:
        user = user_args(argv)[1:]
    except ValueError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return 2
    if any(a in ("-h", "--help") for a in user):
        print(help_text(prog, summary, params))
        return 0
    if user:
        print(f"{prog}: unexpected arguments {user}; node settings are ROS parameters "
              f"(--ros-args -p NAME:=VALUE or --params-file FILE); see --help", file=sys.stderr)
        return 2
    from rclpy.signals import SignalHandlerOptions

    use_fast_publication()
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    install_signal_handlers()
    node = None
    code = 0
    try:
        node = make_node()
        make_executor(node).spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        # A callback publishing while SIGINT/SIGTERM shuts the context down: a clean stop.
        if rclpy.ok():
            raise
    except (ValueError, FileNotFoundError) as exc:  # bad parameters / files at start-up
        print(f"{prog}: {exc}", file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                try:
                    close()
                except Exception as exc:  # never lose the destroy/shutdown below
                    print(f"{prog}: error while closing: {exc}", file=sys.stderr)
                    code = code or 1
            node.destroy_node()
        rclpy.try_shutdown()
    return code
