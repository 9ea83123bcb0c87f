"""Shared pytest fixtures for the soft_quad test suite (helpers: tests/sqtest.py).

``ros_domain`` gives a test its own ROS_DOMAIN_ID and localhost-only
discovery; ``procs`` starts child processes that inherit that environment and
are stopped at teardown; ``rclpy_context`` is an rclpy context on that domain.
"""
import pytest

from sqtest import Procs, next_domain_id  # noqa: F401


@pytest.fixture
def ros_domain(monkeypatch):
    """Own ROS_DOMAIN_ID, localhost-only discovery; returns the domain id."""
    dom = next_domain_id()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(dom))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    return dom


@pytest.fixture
def rclpy_context(ros_domain):
    """An initialised rclpy context on the test's own domain."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    yield ctx
    rclpy.try_shutdown(context=ctx)


@pytest.fixture
def procs(tmp_path):
    ps = Procs(tmp_path)
    yield ps
    ps.close()


