"""Node scaffolding shared by every soft_quad node: parameters and ``main()``.

:func:`declare` declares one parameter with a full ``ParameterDescriptor``
(type, description, read-only flag, numeric range, allowed values) and
returns its value; rclpy itself then rejects values of the wrong type or out
of range, at start-up (``--ros-args -p``, YAML) and at run time
(``ros2 param set``).

:func:`run_node` is the ``main()`` of every node. Its policy:

* **Signals.** rclpy is initialised without its own signal handlers
  (``SignalHandlerOptions.NO``), so a signal never shuts the context down
  behind the node's back. The first SIGINT or SIGTERM asks the node to stop:
  the spin loop returns after the callback that is running (if any). The
  executor waits in slices of ``spin_period_s``, because a Python signal
  handler runs only when the interpreter gets control back: under
  ``use_sim_time`` with ``/clock`` stopped no timer is ever due and an
  unsliced wait would block in C for ever. A second signal while the node is
  still spinning (a callback that does not return) raises
  ``KeyboardInterrupt`` in it.
* **Cleanup with a valid context.** After spinning, the node's optional
  ``on_shutdown()`` runs while the context is still valid (the pneumatics
  node writes and publishes 0 V there and waits for the acknowledgement),
  then the node waits (at most ``ACK_TIMEOUT_S`` of wall time) until every
  reliable subscriber has acknowledged what its publishers sent (a recorder
  that fell behind a fast graph still gets the last messages: once a
  publisher's process is gone its unacknowledged samples cannot be sent
  again), then ``destroy_node()``, then the context is shut down. Signals that
  arrive during cleanup are ignored: cleanup must be bounded, and it puts
  hardware into a safe state that a second Ctrl-C must not cut short.
* **Exit codes.** 0 after a signal, an external shutdown or
  :func:`request_shutdown`; 2 when the node cannot be constructed (bad
  parameters, a refused backend, an existing output), reported as one
  ``FATAL`` log line with the reason (the traceback is logged at DEBUG
  level); an exception raised while the node runs or cleans up is not
  swallowed: it propagates after cleanup (Python's traceback, exit 1).
"""
from __future__ import annotations

import math
import signal
import sys
import traceback
from collections.abc import Callable, Sequence

#: exit code of a node that could not be constructed
EXIT_STARTUP_FAILED = 2


class StartupError(RuntimeError):
    """A node refuses to start; the message is the one-line reason."""


# -- parameters ------------------------------------------------------------------------

def _ptype(default):
    from rcl_interfaces.msg import ParameterType as T
    if isinstance(default, bool):
        return T.PARAMETER_BOOL
    if isinstance(default, int):
        return T.PARAMETER_INTEGER
    if isinstance(default, float):
        return T.PARAMETER_DOUBLE
    if isinstance(default, str):
        return T.PARAMETER_STRING
    if isinstance(default, (list, tuple)) and default:
        first = default[0]
        if isinstance(first, bool):
            return T.PARAMETER_BOOL_ARRAY
        if isinstance(first, int):
            return T.PARAMETER_INTEGER_ARRAY
        if isinstance(first, float):
            return T.PARAMETER_DOUBLE_ARRAY
        if isinstance(first, str):
            return T.PARAMETER_STRING_ARRAY
    raise TypeError(f"no ROS parameter type for default {default!r} (use a non-empty list for arrays)")


def descriptor(name: str, default, description: str, lo=None, hi=None, *, read_only: bool = False,
               choices: Sequence | None = None, step=None):
    """The ``ParameterDescriptor`` that :func:`declare` uses (exposed for tests and tools).

    ``lo``/``hi`` give a closed range for an integer or floating-point
    parameter (both or neither); ``step`` an integer range's step (default 1,
    floating-point ranges are continuous); ``choices`` the allowed values,
    listed in the description and in ``additional_constraints``.
    """
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
    from rcl_interfaces.msg import ParameterType as T

    ptype = _ptype(default)
    if (lo is None) != (hi is None):
        raise ValueError(f"parameter {name}: give both lo and hi, or neither")
    text = description
    constraints = ""
    if choices is not None:
        constraints = "one of: " + ", ".join(str(c) for c in choices)
        text = f"{description} One of: {', '.join(str(c) for c in choices)}."
    d = ParameterDescriptor(name=name, type=ptype, description=text, read_only=read_only,
                            additional_constraints=constraints)
    if lo is not None:
        if ptype == T.PARAMETER_DOUBLE:
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise ValueError(f"parameter {name}: bad range [{lo}, {hi}]")
            d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi),
                                                         step=float(step or 0.0))]
        elif ptype == T.PARAMETER_INTEGER:
            if not lo <= hi:
                raise ValueError(f"parameter {name}: bad range [{lo}, {hi}]")
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=int(step or 1))]
        else:
            raise ValueError(f"parameter {name}: a range needs an integer or floating-point default")
    return d


def declare(node, name: str, default, description: str, lo=None, hi=None, read_only: bool = False,
            choices: Sequence | None = None, step=None):
    """Declare parameter ``name`` on ``node`` with a descriptor; return its value.

    The type follows ``default`` (bool, int, float, str or a non-empty list
    of one of them); see :func:`descriptor` for ``lo``, ``hi``, ``step`` and
    ``choices``. rclpy rejects a value of the wrong type or out of range
    (``InvalidParameterTypeException`` / ``InvalidParameterValueException``);
    a start-up value not among ``choices`` raises ``ValueError``. Choices
    are checked again on every run-time change.
    """
    d = descriptor(name, default, description, lo, hi, read_only=read_only, choices=choices, step=step)
    value = node.declare_parameter(name, default, d).value
    if choices is not None:
        allowed = list(choices)
        if value not in allowed:
            raise ValueError(f"parameter {name}={value!r} must be one of {allowed}")
        _check_choices_on_set(node, name, allowed)
    return value


def _check_choices_on_set(node, name, allowed):
    from rcl_interfaces.msg import SetParametersResult

    def check(params):
        for p in params:
            if p.name == name and p.value not in allowed:
                return SetParametersResult(successful=False, reason=f"{name} must be one of {allowed}")
        return SetParametersResult(successful=True)
    node.add_on_set_parameters_callback(check)


# -- main --------------------------------------------------------------------------------

class _Signals:
    """The signal policy of :func:`run_node` (see the module docstring)."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.requested: str | None = None    # why the node stops: a signal's name or a reason
        self.phase = "spin"                  # 'spin' or 'cleanup'
        self._old = {}

    def install(self):
        for s in self.SIGNALS:
            self._old[s] = signal.signal(s, self._handler)

    def restore(self):
        for s, h in self._old.items():
            signal.signal(s, h)
        self._old.clear()

    def _handler(self, signum, _frame):
        name = signal.Signals(signum).name
        if self.phase == "cleanup":
            print(f"[soft_quad] {name} during shutdown ignored: cleaning up", file=sys.stderr, flush=True)
            return
        if self.requested is not None:
            raise KeyboardInterrupt(f"second signal ({name})")
        self.requested = name


_active: _Signals | None = None


def request_shutdown(reason: str = "requested") -> None:
    """Ask :func:`run_node` to stop spinning (e.g. a node that has finished its work)."""
    if _active is not None and _active.requested is None:
        _active.requested = reason


def shutdown_requested() -> bool:
    """True once a signal or :func:`request_shutdown` asked the running node to stop."""
    return _active is not None and _active.requested is not None


#: environment variable that selects the executor: ``events`` (default) or ``single_threaded``
EXECUTOR_ENV = "SOFT_QUAD_EXECUTOR"
EXECUTORS = ("events", "single_threaded")


def make_executor(context, kind: str | None = None):
    """The executor every soft_quad node spins in.

    ``events`` (default): rclpy's ``EventsExecutor`` (C++; in rclpy since
    Jazzy 7.1.x as ``rclpy.experimental``). ``single_threaded``: rclpy's
    ``SingleThreadedExecutor``, which rebuilds a wait set in Python for every
    callback. Measured on the 2-core development machine with one
    subscriber taking Odometry at 2 kHz from another process, CPU per
    message: SingleThreadedExecutor 360 us (320 us raw), EventsExecutor
    215 us (83 us raw, i.e. the executor itself costs little and
    deserialising in Python is the rest). At the live graph's message rates
    (about 1700 callbacks per simulated second over all nodes) that is the
    difference between a graph slower than real time and one several times
    faster. ``kind`` defaults to ``$SOFT_QUAD_EXECUTOR``; where rclpy has no
    EventsExecutor the single-threaded one is used.
    """
    import os

    kind = kind or os.environ.get(EXECUTOR_ENV, "") or "events"
    if kind not in EXECUTORS:
        raise ValueError(f"{EXECUTOR_ENV}={kind!r}: must be one of {list(EXECUTORS)}")
    if kind == "events":
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            kind = "single_threaded"
        else:
            return EventsExecutor(context=context)
    from rclpy.executors import SingleThreadedExecutor
    return SingleThreadedExecutor(context=context)


def drain_subscriptions(node, subscriptions=None, limit: int = 1_000_000) -> int:
    """Run the callbacks of every message still queued in ``node``'s subscriptions; returns how many.

    For a node's ``on_shutdown``: a signal ends the spin loop at once, but a
    node that fell behind (a recorder while the graph runs several times
    faster than real time) still holds messages that the middleware has
    delivered and the executor has not yet handed over. ``subscriptions``:
    only these; default every subscription of the node except ``/clock``.
    Needs a valid context (``on_shutdown`` has one).
    """
    n = 0
    if subscriptions is None:
        subscriptions = [s for s in node.subscriptions if s.topic_name != "/clock"]
    for sub in list(subscriptions):
        while n < limit:
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                break
            sub.callback(taken[0])
            n += 1
    return n


#: a stopping node waits at most this long [wall s] for its reliable subscribers' acknowledgements:
#: longer than Fast DDS's default heartbeat period (3 s), after which a lost sample is sent again
ACK_TIMEOUT_S = 4.0


def wait_for_acknowledgements(node, timeout_s: float = ACK_TIMEOUT_S) -> bool:
    """Wait until every reliable subscriber of ``node``'s publishers has acknowledged all they sent.

    Wall time (a bound on the shutdown, also when ``/clock`` has stopped); True when all did.
    """
    import time

    from rclpy.duration import Duration

    end = time.monotonic() + timeout_s
    for pub in list(node.publishers):
        left = end - time.monotonic()
        if left <= 0:
            return False
        try:
            if not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                return False
        except Exception:  # noqa: BLE001 - a middleware without acknowledgements: nothing to wait for
            pass
    return True


def spin_until_shutdown(node, spin_period_s: float = 0.1) -> None:
    """Execute ``node``'s callbacks until a stop is requested or the context goes down."""
    executor = make_executor(node.context)
    executor.add_node(node)
    try:
        while node.context.ok() and not shutdown_requested():
            executor.spin_once(timeout_sec=spin_period_s)
    finally:
        executor.remove_node(node)
        executor.shutdown(timeout_sec=0)


def run_node(factory: Callable[[], object], name: str, args=None, *, spin_period_s: float = 0.1) -> int:
    """Initialise rclpy, construct the node, spin it, clean up; returns the exit code.

    ``factory()`` constructs the node (it runs after ``rclpy.init``);
    ``name`` is the node's default name, used in the FATAL line when the
    construction fails. ``args`` is passed to ``rclpy.init`` (``None`` =
    ``sys.argv``). A node may define ``on_shutdown()``, which runs after
    spinning with the context still valid. Policy: module docstring.
    Console scripts: ``def main(args=None): return run_node(MyNode, "my_node", args)``.
    """
    global _active
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    sig = _Signals()
    sig.install()
    _active = sig
    node = None
    try:
        try:
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
            node = factory()
        except KeyboardInterrupt:       # a signal while the node was being constructed
            return 0
        except Exception as e:
            log = rclpy.logging.get_logger(name)
            log.fatal(f"cannot start: {type(e).__name__}: {e}".replace("\n", " "))
            log.debug("".join(traceback.format_exception(e)))
            return EXIT_STARTUP_FAILED
        if sig.requested is not None:   # the signal came while constructing, after it was handled
            return 0
        try:
            spin_until_shutdown(node, spin_period_s)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        return 0
    finally:
        sig.phase = "cleanup"
        try:
            if node is not None:
                try:
                    hook = getattr(node, "on_shutdown", None)
                    if hook is not None:
                        hook()
                    wait_for_acknowledgements(node)
                finally:
                    node.destroy_node()
        finally:
            rclpy.try_shutdown()
            sig.restore()
            _active = None
