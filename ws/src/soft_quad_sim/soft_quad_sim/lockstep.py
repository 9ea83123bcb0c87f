"""Time-stamped command schedule for the sim node's lockstep mode (ROS-free).

Why: on a live graph the gait generator runs on the sim's ``/clock`` and the
sim applies whatever ``limb_curves`` arrived last. How late a command arrives
(in sim time) then depends on the machine's load: a 22 ms GIF frame, a busy
core or DDS jitter hold the sim's command for several steps, and the trot,
which is sensitive to command timing, walked anywhere between -1.2 and
+5.8 cm/s over 6 s of the same main job (measured, sim README).

Lockstep (parameter ``lockstep``): every command is applied at the sim time
of its stamp, and the sim does not step past the sim time its commands cover.

* A command stamped t_n is applied at the first step that starts at
  T >= t_n (the latest such command wins; commands stamped in the future wait).
* A command covers [t_n, t_n + period), ``period`` = the controller's sample
  period (``lockstep_period_s``, 1 / gait_generator's ``rate_hz``).
* Until the first command arrives the start pose counts as a command
  covering [0, period): the sim steps just past the controller's first due
  time and waits there, up to ``first_timeout_s`` (the controller may still be
  starting), so a run does not depend on when the controller came up either.
* If no command covers T for ``timeout_s`` of wall time (``first_timeout_s``
  for the first one), the sim steps on with the last command (the controller
  stalled or stopped) and reports it once; lockstep resumes as soon as
  commands cover the sim time again.

With this the commands a trot sees depend only on their stamps, not on when
they were delivered. The controller must put its samples on its timer's grid
(gait_generator does) so that the sample for the sim's current time is due
at a time the sim has already reached.
"""
from __future__ import annotations

import bisect
import math


class CommandSchedule:
    """Commands keyed by stamp [s, sim time]; see the module docstring."""

    def __init__(self, period_s: float, timeout_s: float, first_timeout_s: float = 30.0):
        if not (math.isfinite(period_s) and period_s > 0):
            raise ValueError(f"lockstep period must be > 0 s, got {period_s!r}")
        for name, v in (("timeout", timeout_s), ("first-command timeout", first_timeout_s)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"lockstep {name} must be >= 0 s, got {v!r}")
        self.first_timeout_s = float(first_timeout_s)
        self.period_s = float(period_s)
        self.timeout_s = float(timeout_s)
        self._stamps: list[float] = []
        self._cmds: list = []
        self.applied_stamp: float | None = None
        self._blocked_since: float | None = None
        self.suspended = False

    def push(self, stamp_s: float, command) -> None:
        """Queue a (validated) command; a repeated stamp replaces the earlier one."""
        if not math.isfinite(stamp_s):
            raise ValueError(f"command stamp must be finite, got {stamp_s!r}")
        i = bisect.bisect_left(self._stamps, stamp_s)
        if i < len(self._stamps) and self._stamps[i] == stamp_s:
            self._cmds[i] = command
        else:
            self._stamps.insert(i, stamp_s)
            self._cmds.insert(i, command)

    def due(self, t_s: float):
        """The command to apply for the step that starts at sim time ``t_s`` (None = keep the current one).

        Drops every queued command stamped <= t_s and returns the latest of them.
        """
        i = bisect.bisect_right(self._stamps, t_s + 1e-9)
        if i == 0:
            return None
        cmd = self._cmds[i - 1]
        self.applied_stamp = self._stamps[i - 1]
        del self._stamps[:i], self._cmds[:i]
        return cmd

    def _latest(self) -> float:
        """Stamp of the newest command known; 0 (the start pose) before the first one."""
        if self._stamps:
            return self._stamps[-1]
        return 0.0 if self.applied_stamp is None else self.applied_stamp

    @property
    def started(self) -> bool:
        return self.applied_stamp is not None or bool(self._stamps)

    def covered(self, t_s: float) -> bool:
        """True if the commands received (before the first one: the start pose) cover sim time ``t_s``."""
        return t_s < self._latest() + self.period_s - 1e-9

    def may_step(self, t_s: float, wall_s: float) -> tuple[bool, str]:
        """(step now?, message to log once or '') for the step that starts at ``t_s``."""
        if self.covered(t_s):
            msg = ""
            if self.suspended:
                msg = f"lockstep resumed at sim time {t_s:.3f} s"
            self.suspended = False
            self._blocked_since = None
            return True, msg
        if self.suspended:
            return True, ""
        if self._blocked_since is None:
            self._blocked_since = wall_s
        limit = self.timeout_s if self.started else self.first_timeout_s
        if wall_s - self._blocked_since >= limit:
            self.suspended = True
            if not self.started:
                return True, (f"lockstep: no limb_curves within {limit:g} s; running without a controller "
                              f"(lockstep engages with the first command)")
            return True, (f"lockstep: no limb_curves for sim time {t_s:.3f} s (latest stamp {self._latest():.3f} s) "
                          f"within {limit:g} s; stepping on with the last command "
                          f"(is the controller running, on use_sim_time?)")
        return False, ""
