"""The closed loop on odometry (soft_quad_gait.velocity_loop) and its use by the generator, ROS-free.

The plant is a fake robot that walks the map's prediction times a gain error
(what an imperfect map does), with a trot's per-step surge and sway on top.
"""
import math
import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import gait_map_synth as S  # noqa: E402

from soft_quad_gait.gaits import PAPER_BEST_TROT, GaitParams  # noqa: E402
from soft_quad_gait.generator import CommandError, GaitGenerator, GeneratorConfig  # noqa: E402
from soft_quad_gait.velocity_loop import CycleAverager, LoopConfig, VelocityLoop  # noqa: E402


class FakeRobot:
    """Integrates v, omega (unicycle) with a trot-like surge; returns odometry poses at 60 Hz."""

    def __init__(self):
        self.x = self.y = self.yaw = 0.0
        self.t = 0.0

    def run(self, v, w, seconds, period_s=2.0, dt=1 / 60):
        out = []
        for _ in range(int(round(seconds / dt))):
            surge = 1.0 + 0.5 * math.sin(2 * math.pi * self.t / (period_s / 2))
            self.yaw += w * dt
            self.x += v * surge * math.cos(self.yaw) * dt
            self.y += v * surge * math.sin(self.yaw) * dt
            self.t += dt
            out.append((self.t, self.x, self.y, self.yaw))
        return out


def test_averager_measures_speed_and_yaw_rate_over_one_window():
    rob = FakeRobot()
    av = CycleAverager()
    ms = [m for p in rob.run(0.05, 0.1, 10.0) if (m := av.add(*p, window_s=2.0)) is not None]
    assert len(ms) == 4
    for m in ms:
        assert m.duration_s == pytest.approx(2.0, abs=0.02)
        assert m.speed_mps == pytest.approx(0.05, rel=0.02)        # whole surge periods average out
        assert m.yaw_rate_rad_s == pytest.approx(0.1, rel=1e-3)


def test_averager_discards_jumps_time_going_back_and_nan():
    av = CycleAverager(max_step_m=0.2)
    assert av.add(0.0, 0.0, 0.0, 0.0, 1.0) is None
    assert av.add(0.1, 0.001, 0.0, 0.0, 1.0) is None
    av.add(0.2, 5.0, 0.0, 0.0, 1.0)                               # a reset / teleport
    assert av.discarded == 1 and "jumped" in av.last_reason and not av.running
    av.add(0.3, 5.0, 0.0, 0.0, 1.0)
    av.add(0.25, 5.0, 0.0, 0.0, 1.0)
    assert "back in time" in av.last_reason
    av.add(float("nan"), 0, 0, 0, 1.0)
    assert "non-finite" in av.last_reason
    av.add(1.0, 5.0, 0.0, 0.0, 1.0)
    av.add(1.9, 5.0, 0.0, 0.0, 1.0)                               # gap of 0.9 s > half a window
    assert "gap" in av.last_reason


def _run_loop(loop, plant, cycles, period=2.0):
    rob = FakeRobot()
    tgt = []
    for _ in range(cycles):
        v, w = plant(*loop.target)
        for p in rob.run(v, w, period, period_s=period):
            loop.on_odom(*p, period_s=period)
        tgt.append(loop.target)
    return tgt, rob


def test_loop_removes_a_gain_error_within_a_few_cycles():
    loop = VelocityLoop(LoopConfig(gain_speed=0.5, gain_yaw=0.5))
    loop.set_command(0.05, 0.1)
    seen = []

    def plant(v, w):                       # the map is 30 % optimistic on speed, 40 % on the turn
        seen.append((0.7 * v, 0.6 * w))
        return seen[-1]
    _run_loop(loop, plant, 14)
    v, w = seen[-1]
    assert v == pytest.approx(0.05, rel=0.05) and w == pytest.approx(0.1, rel=0.05)
    assert seen[0][0] == pytest.approx(0.035)                   # open loop at first


def test_loop_does_not_wind_up_or_flip_the_turn():
    env = lambda v, w: (min(v, 0.06), min(max(w, -0.08), 0.08))  # noqa: E731
    loop = VelocityLoop(LoopConfig(gain_speed=1.0, gain_yaw=1.0, max_speed_correction_mps=1.0,
                                   max_yaw_correction_rad_s=2.0), clamp=env)
    loop.set_command(0.05, 0.05)
    # a robot that turns the wrong way whatever it is asked (a broken map): the target must not go negative
    tg, _ = _run_loop(loop, lambda v, w: (0.5 * v, -abs(w) - 0.01), 10)
    assert all(t[1] >= 0.0 for t in tg)
    assert all(t[0] <= 0.06 + 1e-12 and t[1] <= 0.08 + 1e-12 for t in tg)   # clamped: no wind-up
    # once the robot responds again, the target comes back at once (nothing accumulated beyond the clamp)
    tg, _ = _run_loop(loop, lambda v, w: (v, w), 2)
    assert tg[-1][0] <= 0.06 and tg[-1][1] <= 0.08


def test_loop_bounds_and_resets():
    loop = VelocityLoop(LoopConfig(gain_speed=1.0, max_speed_correction_mps=0.01, gain_yaw=1.0,
                                   max_yaw_correction_rad_s=0.02))
    loop.set_command(0.05, 0.0)
    tg, _ = _run_loop(loop, lambda v, w: (0.0, 0.2), 5)          # a robot that does not walk (lifted)
    assert tg[-1][0] == pytest.approx(0.06) and tg[-1][1] == pytest.approx(-0.02)
    assert not loop.set_command(0.05, 0.0)                        # same command: keeps the target
    assert loop.set_command(0.04, 0.0) and loop.target == (0.04, 0.0)
    loop.stop()
    assert loop.target is None and loop.on_odom(0.0, 0, 0, 0, 1.0) is None
    with pytest.raises(ValueError, match="gain_speed"):
        LoopConfig(gain_speed=1.5).validate()


def test_first_window_after_a_new_command_is_measured_not_used():
    """The robot is still changing gait in the first window after a new command: that window is
    measured (kept in the history) but corrects nothing; the loop's own corrections do not restart
    the wait, a new command does."""
    loop = VelocityLoop(LoopConfig(gain_speed=0.5, gain_yaw=0.5))
    loop.set_command(0.05, 0.1)
    rob = FakeRobot()
    ends = []

    def window(v, w):
        n_before = len(loop.history)
        changed = None
        for p in rob.run(v, w, 2.0 + 1 / 60, period_s=2.0):
            r = loop.on_odom(*p, period_s=2.0)
            changed = r if r is not None else changed
        ends.append(len(loop.history) - n_before)
        return changed
    # first window: a transient walk far off the command, measured but the target stays the command
    assert window(0.01, -0.05) is None and loop.target == (0.05, 0.1) and loop.updates == 0
    assert ends == [1] and loop.history[-1][1] is None
    assert loop.history[-1][0].speed_mps == pytest.approx(0.01, rel=0.3)
    # second window: 20 % slow and 40 % under-turning -> corrected upwards
    t = window(0.04, 0.06)
    assert t is not None and t[0] > 0.05 and t[1] > 0.1 and loop.updates == 1
    # a third window under the corrected target is used at once (the loop's own change is small)
    assert window(0.045, 0.08) is not None and loop.updates == 2
    # a new command: its first window is not used again
    assert loop.set_command(0.03, 0.0)
    assert window(0.06, 0.1) is None and loop.target == (0.03, 0.0) and loop.updates == 2
    assert window(0.02, 0.0) is not None and loop.updates == 3
    # skip_windows = 0: the first window already corrects
    loop = VelocityLoop(LoopConfig(skip_windows=0))
    loop.set_command(0.05, 0.1)
    assert window(0.01, -0.05) is not None


def _gen(**cfg):
    return GaitGenerator(PAPER_BEST_TROT, GeneratorConfig(blend_time_s=0.5, teleop_timeout_s=0.0, **cfg), t0=0.0,
                         gait_map=S.gait_map())


def test_generator_cmd_vel_goes_through_the_map():
    gen = _gen()
    vc = gen.cmd_vel(0.05, 0.03, 0.0)
    assert not vc.clamp.clamped and vc.params.gait == "trot" and vc.params.differential_stride > 0
    assert vc.predicted[0] == pytest.approx(0.05, abs=2e-4) and vc.predicted[1] == pytest.approx(0.03, abs=5e-4)
    assert gen.params == vc.params
    vc = gen.cmd_vel(0.5, 0.0, 0.1)                               # far too fast: clamped, with the reason
    assert vc.clamp.reasons[0][0] == "speed" and vc.speed_mps == pytest.approx(0.09)
    assert gen.cmd_vel(0.0, 0.0, 0.2).stand
    with pytest.raises(CommandError) as e:
        gen.cmd_vel(0.0, 0.3, 0.3)
    assert e.value.key == "spin_in_place"
    for bad in (float("nan"), float("inf")):
        with pytest.raises(CommandError) as e:
            gen.cmd_vel(bad, 0.0, 0.4)
        assert e.value.key == "non_finite"
    gen2 = GaitGenerator(PAPER_BEST_TROT, GeneratorConfig(), gait_map=None)
    with pytest.raises(CommandError, match="gait map"):
        gen2.cmd_vel(0.05, 0.0, 0.0)


def test_generator_closes_the_loop_once_per_cycle_after_the_blend():
    gen = _gen()
    gen.cmd_vel(0.05, 0.0, 0.0)
    rob = FakeRobot()
    changes = []
    t = 0.0
    for _ in range(12 * 60):                 # 12 s of odometry at 60 Hz, the robot 20 % slow
        p = gen.params
        v = 0.8 * 0.05 if not changes else 0.8 * gen.loop.target[0]
        rob.run(v, 0.0, 1 / 60)
        t = rob.t
        for _k in range(2):                   # the generator runs its samples (blends end)
            gen.step(t)
        r = gen.odometry(t, rob.x, rob.y, rob.yaw)
        if r is not None:
            changes.append((t, r))
        del p
    assert changes, "the loop never corrected"
    period = gen.current_gait.period_s
    ts = [c[0] for c in changes]
    assert ts[0] >= 0.5 + 0.5 + period - 0.05           # blend + settle + one window
    assert all(b - a >= period - 0.05 for a, b in zip(ts, ts[1:], strict=False))
    assert gen.loop.target[0] > 0.05 and any("closed loop" in e for e in gen.events)


def test_gait_command_turn_radius_is_achieved_radius_and_stops_the_loop():
    gen = _gen()
    gen.cmd_vel(0.05, 0.0, 0.0)
    p, note = gen.gait_command(1.0, gait=1, frequency_hz=0.4, turn_radius_m=0.6, stride_radius_m=0.05,
                               duty_cycle=0.0, x_d_m=0.0, delta_t_s=0.0, omega_d_rad=math.pi / 2)
    assert gen.velocity is None and gen.loop.command is None
    assert p.turn_radius_m == 0.0 and p.differential_stride > 0 and "achieved" in note
    p, note = gen.gait_command(2.0, gait=2, frequency_hz=0.5, turn_radius_m=1.0, stride_radius_m=0.0,
                               duty_cycle=0.0, x_d_m=0.0, delta_t_s=0.0, omega_d_rad=math.pi / 2)
    assert p.gait == "crawl" and p.turn_radius_m == 1.0 and "design radius" in note
    assert GaitParams(**{**p.to_dict()}) == p
