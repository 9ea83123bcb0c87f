"""CommandSchedule (the sim node's lockstep mode), ROS-free."""
import math

import pytest

from soft_quad_sim.lockstep import CommandSchedule


def test_commands_apply_at_their_stamps_not_on_arrival():
    s = CommandSchedule(period_s=0.01, timeout_s=1.0)
    s.push(0.02, "b")
    s.push(0.01, "a")          # out of order on the wire
    s.push(0.03, "c")          # in the future
    assert s.due(0.005) is None and s.applied_stamp is None
    assert s.due(0.0125) == "a"
    assert s.due(0.0125) is None            # applied once, then kept by the sim
    assert s.due(0.05) == "c"               # 'b' was overtaken: the latest due one wins
    assert s.applied_stamp == pytest.approx(0.03)


def test_a_repeated_stamp_replaces_the_command():
    s = CommandSchedule(0.01, 1.0)
    s.push(0.01, "old")
    s.push(0.01, "new")
    assert s.due(0.01) == "new"


def test_waits_for_the_first_command_just_past_its_due_time():
    s = CommandSchedule(0.01, timeout_s=1.0, first_timeout_s=30.0)
    assert s.may_step(0.0083, wall_s=0.0) == (True, "")       # the start pose covers [0, 0.01)
    assert s.may_step(0.0125, wall_s=0.0) == (False, "")      # the controller's first sample is due
    assert s.may_step(0.0125, wall_s=29.0) == (False, "")     # longer patience for the first one
    s.push(0.01, "first")
    assert s.may_step(0.0125, wall_s=29.5) == (True, "") and s.due(0.0125) == "first"


def test_no_controller_at_all_runs_free_after_the_first_timeout():
    s = CommandSchedule(0.01, timeout_s=1.0, first_timeout_s=2.0)
    assert not s.may_step(0.0125, wall_s=0.0)[0]
    ok, msg = s.may_step(0.0125, wall_s=2.0)
    assert ok and "without a controller" in msg
    assert s.may_step(3.0, wall_s=2.1) == (True, "")


def test_waits_at_the_edge_of_what_the_commands_cover():
    s = CommandSchedule(0.01, timeout_s=1.0)
    s.push(0.10, "x")
    assert s.may_step(0.105, 0.0)[0] and s.due(0.105) == "x"
    assert s.may_step(0.1099, 0.0)[0]                 # still inside [0.10, 0.11)
    assert s.may_step(0.11, 0.0) == (False, "")       # needs the next sample
    assert s.may_step(0.11, 0.5) == (False, "")
    s.push(0.11, "y")
    assert s.may_step(0.11, 0.6) == (True, "")


def test_timeout_steps_on_once_reported_then_resumes():
    s = CommandSchedule(0.01, timeout_s=1.0)
    s.push(0.10, "x")
    s.due(0.10)
    assert not s.may_step(0.12, wall_s=10.0)[0]
    ok, msg = s.may_step(0.12, wall_s=11.0)
    assert ok and "stepping on with the last command" in msg and s.suspended
    assert s.may_step(0.20, wall_s=11.1) == (True, "")        # reported once
    s.push(0.21, "z")
    ok, msg = s.may_step(0.205, wall_s=11.2)
    assert ok and "resumed" in msg and not s.suspended


@pytest.mark.parametrize("period,timeout,first", [(0.0, 1.0, 1.0), (-1.0, 1.0, 1.0), (math.nan, 1.0, 1.0),
                                                  (0.01, -1.0, 1.0), (0.01, math.inf, 1.0), (0.01, 1.0, -1.0)])
def test_bad_settings_rejected(period, timeout, first):
    with pytest.raises(ValueError):
        CommandSchedule(period, timeout, first)


def test_non_finite_stamp_rejected():
    with pytest.raises(ValueError):
        CommandSchedule(0.01, 1.0).push(math.nan, "x")
