"""Small ROS helpers shared by the two nodes (parameters, signals, shutdown)."""
from __future__ import annotations

import signal

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType


def declare(node, name, default, description, lo=None, hi=None, read_only=False, choices=None):
    """Declare a parameter with a descriptor (and a range for numbers); return its value."""
    if isinstance(default, bool):
        ptype = ParameterType.PARAMETER_BOOL
    elif isinstance(default, int):
        ptype = ParameterType.PARAMETER_INTEGER
    elif isinstance(default, float):
        ptype = ParameterType.PARAMETER_DOUBLE
    else:
        ptype = ParameterType.PARAMETER_STRING
    desc = description + (f" One of: {', '.join(choices)}." if choices else "")
    d = ParameterDescriptor(name=name, type=ptype, description=desc, read_only=read_only)
    if lo is not None and ptype == ParameterType.PARAMETER_DOUBLE:
        d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    elif lo is not None and ptype == ParameterType.PARAMETER_INTEGER:
        d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    value = node.declare_parameter(name, default, d).value
    if choices is not None and value not in choices:
        raise ValueError(f"parameter {name}={value!r} must be one of {list(choices)}")
    return value


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt(f"signal {signum}")


def install_signal_handlers() -> None:
    """SIGINT and SIGTERM both raise KeyboardInterrupt in the main thread.

    The nodes init rclpy with SignalHandlerOptions.NO so that the context is
    still valid in the ``finally`` block: they must publish and write 0 V
    *before* rclpy shuts down.
    """
    signal.signal(signal.SIGINT, _raise_interrupt)
    signal.signal(signal.SIGTERM, _raise_interrupt)


def spin(node, period_s: float = 0.1) -> None:
    """``rclpy.spin(node)`` that still notices SIGINT/SIGTERM when nothing wakes it.

    Without rclpy's own signal handlers (see install_signal_handlers) nothing
    interrupts the executor's wait: under ``use_sim_time`` with ``/clock``
    stopped no timer is ever due, the wait blocks in C, and a Python signal
    handler would never run. Waiting in slices of ``period_s`` returns to the
    interpreter often enough for the handler to raise.
    """
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        while node.context.ok():
            executor.spin_once(timeout_sec=period_s)
    finally:
        executor.remove_node(node)
        executor.shutdown(timeout_sec=0)
