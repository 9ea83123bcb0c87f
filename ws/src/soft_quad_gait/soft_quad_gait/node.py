"""gait_generator node: publishes LimbCurves on ``limb_curves`` from the gait core.

Subscribes ``cmd_vel`` (geometry_msgs/Twist: net forward speed [m/s] and mean
yaw rate [rad/s], through the measured gait map), ``gait_command``
(soft_quad_msgs/GaitCommand) and the odometry on ``odom_topic``
(nav_msgs/Odometry, default ``odom``: the closed loop). Publishes
``diagnostics`` (diagnostic_msgs/DiagnosticArray: one status when a cmd_vel
is refused or clamped for a new reason, one when commands are fine again),
``gait_envelope`` (soft_quad_msgs/GaitEnvelope, latched) and
``cmd_vel_accepted`` (geometry_msgs/TwistStamped: the velocity the generator
walks for, after clamping). Parameters, the map and the switching rules are
documented in ../README.md, config/gait_generator.yaml, soft_quad_gait.generator,
soft_quad_gait.gait_map and soft_quad_gait.velocity_loop. This module only
declares parameters, converts messages and calls
:class:`soft_quad_gait.generator.GaitGenerator`.
"""
from __future__ import annotations

import math
import re
import sys
import time
from dataclasses import fields, replace

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType, JumpThreshold
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from soft_quad_core.cdr import CdrTemplate, read_stamped_f64
from soft_quad_core.rosnode import StartupError, declare, run_node
from soft_quad_core.timing import EventTrace
from soft_quad_msgs.msg import GaitCommand, GaitEnvelope, LimbCurves

from .gait_map import GaitMap, GaitMapError, default_map_path
from .gaits import GAITS, RANGES, Gait, GaitError, GaitParams
from .generator import CommandError, GaitGenerator, GeneratorConfig, describe_changes
from .velocity_loop import LOOP_RANGES, LoopConfig

_GAIT_DOC = {
    "frequency_hz": "limb actuation frequency f = 1/tau [Hz] (Table IV range)",
    "stride_radius_m": "trajectory stride radius rho [m], inner-limb rho_I when turning (eqs. 13, 24)",
    "duty_cycle": "duty cycle D (eq. 15); fixes the stance angle varphi = pi D",
    "x_d_m": "distance x_d from the limb origin to the trajectory origin along +X_j (down) [m]",
    "delta_t_s": "trot time shift Delta t [s] (eq. 20): stance lasts t_s + Delta t",
    "turn_radius_m": "start-up gait: eqs. 21-25 design radius lambda [m]; 0 straight, > 0 left, < 0 right "
                     "(REP-103); cmd_vel and gait_command turn at an achieved radius through the gait map",
    "omega_d_rad": "crawl phase shift between diagonal pairs [rad], in [0, pi]",
    "heel_offset_m": "d_O = d_I of eq. (24) [m]; 0 = from the limb kinematics (eq. 5c)",
    "differential_stride": "start-up gait: inner stride (1 - |delta|) rho, > 0 turns left, |delta| > 1 steps the "
                           "inner limbs backward (the gait map's turn lever)",
    "body_bend_rad": "start-up gait: body bend phi_B [rad], + = curved for a left turn (the gait map's bend lever)",
}
_GAIT_FLOAT_RANGES = dict(RANGES, turn_radius_m=(-100.0, 100.0), heel_offset_m=(0.0, 0.5))

_G = GeneratorConfig()
_CONFIG = {
    # name: (default, lo, hi, description); the generator's defaults are GeneratorConfig's
    "rate_hz": (100.0, 1.0, 2000.0, "publishing rate of limb_curves [Hz] on the node clock"),
    "horizon_s": (0.0, 0.0, 0.5, "publish each sample this long before its stamp [s]: the consumers (sim, "
                  "pneumatics) apply it at its stamp, and a sim in lockstep need not wait for every sample; "
                  "commands take effect at the first sample not yet sent. 0 = at its stamp"),
    "teleop_timeout_s": (_G.teleop_timeout_s, 0.0, 3600.0,
                         "return to stand when no cmd_vel/gait_command arrived for this long [s]; 0 disables"),
    "blend_time_s": (_G.blend_time_s, 0.0, 10.0, "cross-fade time between the old and the new gait [s]"),
    "max_change_per_sample_rad": (_G.max_change_per_sample_rad, 0.001, math.pi,
                                  "hard bound on |d kappa_j| per sample, kappa = phi (cos theta, sin theta) [rad]"),
    "cmd_vel_deadband_mps": (_G.cmd_vel_deadband_mps, 0.0, 1.0, "|linear.x| below this is zero speed [m/s]"),
    "cmd_vel_yaw_deadband_rad_s": (_G.cmd_vel_yaw_deadband_rad_s, 0.0, 1.0,
                                   "|angular.z| below this is straight [rad/s]"),
    "closed_loop_settle_s": (_G.closed_loop_settle_s, 0.0, 10.0,
                             "closed loop: wait this long after a gait change before measuring [s]"),
    "odom_timeout_s": (1.0, 0.05, 60.0, "odometry older than this counts as lost: feedforward only [s]"),
}
_LOOP = {
    "closed_loop_gain_speed": ("gain_speed", 0.5, "closed loop: fraction of a cycle's speed error corrected per "
                               "cycle (0 = open loop, 1 = all at once)"),
    "closed_loop_gain_yaw": ("gain_yaw", 0.5, "closed loop: fraction of a cycle's yaw-rate error corrected per cycle"),
    "closed_loop_max_speed_correction_mps": ("max_speed_correction_mps", 0.05,
                                             "closed loop: the map is asked for at most this much more or less "
                                             "speed than commanded [m/s]"),
    "closed_loop_max_yaw_correction_rad_s": ("max_yaw_correction_rad_s", 0.15,
                                             "closed loop: at most this much more or less yaw rate than commanded "
                                             "[rad/s]"),
}
#: Throttle of the warnings about refused or clamped commands, per reason [wall s].
WARN_PERIOD_S = 1.0


class GaitGeneratorNode(Node):
    def __init__(self, **kw):
        super().__init__("gait_generator", **kw)
        d = GaitParams()
        for name in ("frequency_hz", "stride_radius_m", "duty_cycle", "x_d_m", "delta_t_s",
                     "turn_radius_m", "omega_d_rad", "heel_offset_m", "differential_stride", "body_bend_rad"):
            lo, hi = _GAIT_FLOAT_RANGES[name]
            declare(self, name, float(getattr(d, name)), _GAIT_DOC[name], lo, hi)
        declare(self, "gait", d.gait, "gait to run.", choices=GAITS)
        declare(self, "direction", 1, "+1 walk forward, -1 backward", -1, 1, step=2)
        for name, (default, lo, hi, text) in _CONFIG.items():
            declare(self, name, default, text, lo, hi)
        for name, (_, default, text) in _LOOP.items():
            lo, hi = LOOP_RANGES[_LOOP[name][0]]
            declare(self, name, default, text, lo, hi)
        declare(self, "start_standing", False, "start in stand instead of the configured gait")
        declare(self, "frame_id", "base_link", "header.frame_id of limb_curves")
        declare(self, "gait_map_file", "", "the measured gait map of cmd_vel (JSON); '' = the package's map of the "
                "default PyBullet model (soft_quad_gait/data/gait_map_pybullet.json)", read_only=True)
        declare(self, "odom_topic", "odom", "nav_msgs/Odometry of the closed loop (the sim's, motion capture, "
                "visual odometry...)", read_only=True)
        declare(self, "closed_loop", True, "correct the gait map once per gait cycle from odometry, when odometry "
                "arrives on odom_topic (false = feedforward only)")
        declare(self, "wait_for_subscribers", 0,
                "publish no limb_curves until the topic has this many matched subscribers (the sim, the "
                "pneumatics, a recorder) and the node clock runs, so none misses the start of the run; "
                "0 = at once", 0, 100,
                read_only=True)
        declare(self, "wait_timeout_s", 30.0, "publish anyway (with a warning) after waiting this long for "
                "subscribers [wall s]", 0.0, 3600.0, read_only=True)
        declare(self, "trace_path", "", "write a CSV of every sample published with the clock reading it "
                "answered and their CLOCK_MONOTONIC times here at exit ('' = off; benchmarks/graph_speed.py)",
                read_only=True)

        params = self._gait_params_from({})
        Gait(params)      # raises GaitError with the reason: run_node reports it
        self._initial = params
        path = self.get_parameter("gait_map_file").value or str(default_map_path("pybullet"))
        try:
            self._map = GaitMap.load(path)
        except GaitMapError as e:
            raise StartupError(f"gait map: {e}") from None
        self._loop_config = self._loop_config_from({})
        self._warned: dict[str, float] = {}       # reason key -> wall time of its last warning
        self._diag_keys: tuple = ()               # reasons of the last diagnostic published
        self._odom_topic = self.get_parameter("odom_topic").value
        self._odom_last = None                    # node time of the last odometry
        self._odom_state = "waiting"              # waiting | live | lost
        self._gen: GaitGenerator | None = None
        self._config = self._config_from({})
        self._frame_id = self.get_parameter("frame_id").value
        self._curves_cdr = self._curves_template(self._frame_id)
        # depth: a horizon of samples goes out at once, and a recorder must lose none
        self._pub = self.create_publisher(LimbCurves, "limb_curves", 1000)
        self.create_subscription(Twist, "cmd_vel", self._on_cmd_vel, 10)
        self.create_subscription(GaitCommand, "gait_command", self._on_gait_command, 10)
        # raw: the stamp and the pose are read from the bytes (building a Python Odometry per message
        # costs more than its delivery)
        self.create_subscription(Odometry, self._odom_topic, self._on_odom,
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT), raw=True)
        self._diag_pub = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        self._accepted_pub = self.create_publisher(TwistStamped, "cmd_vel_accepted", 10)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._env_pub = self.create_publisher(GaitEnvelope, "gait_envelope", latched)
        self._publish_envelope()
        self.create_timer(0.5, self._check_odom)
        self._timer = None
        self._next_ns = None
        self._grid0_ns = 0                # the grid's first sample [ns]: the blocks' origin
        self._last_tick_ns = None
        self._clock_rx_ns = None          # (clock reading, CLOCK_MONOTONIC when it arrived): trace only
        trace_path = str(self.get_parameter("trace_path").value)
        self._trace = EventTrace(trace_path, ("event", "stamp_ns", "clock_ns", "clock_rx_mono_ns", "mono_ns")) \
            if trace_path else None
        if self._trace is not None:
            self._jump_handle = self.get_clock().create_jump_callback(JumpThreshold(min_forward=Duration(nanoseconds=1),
                                                                min_backward=None, on_clock_change=True),
                                                  post_callback=self._on_clock_jump)
        self._make_timer()
        # held start: polled on the steady clock (wall), because sim time does not advance before the
        # first samples go out (a sim in lockstep waits for them)
        self._wait_for = int(self.get_parameter("wait_for_subscribers").value)
        self._wait_until = time.monotonic() + float(self.get_parameter("wait_timeout_s").value)
        self._wait_timer = None
        if self._wait_for > 0:
            self.get_logger().info(f"holding limb_curves until it has {self._wait_for} subscriber(s)")
            self._wait_timer = self.create_timer(0.01, self._poll_subscribers,
                                                 clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.add_on_set_parameters_callback(self._validate_params)
        self.add_post_set_parameters_callback(self._apply_params)
        self.get_logger().info(
            f"publishing limb_curves at {self.get_parameter('rate_hz').value:g} Hz: "
            f"{'stand' if self.get_parameter('start_standing').value else params.gait} "
            f"(f = {params.frequency_hz:g} Hz, rho = {params.stride_radius_m:g} m, D = {params.duty_cycle:g}, "
            f"x_d = {params.x_d_m:g} m, delta_t = {params.delta_t_s:g} s, lambda = {params.turn_radius_m:g} m)")
        self.get_logger().info(self._map.describe())
        self.get_logger().info(
            f"no odometry on '{self._odom_topic}' yet: cmd_vel runs the gait map feedforward only"
            + ("; the closed loop starts when odometry arrives" if self.get_parameter("closed_loop").value
               else " (closed_loop is false)"))

    # -- parameters -------------------------------------------------------------
    def _value(self, name, overrides):
        return overrides[name] if name in overrides else self.get_parameter(name).value

    def _gait_params_from(self, overrides, base: GaitParams | None = None) -> GaitParams:
        kw = {}
        for f in fields(GaitParams):
            if base is not None and f.name not in overrides:
                continue
            kw[f.name] = self._value(f.name, overrides)
        return replace(base, **kw) if base is not None else GaitParams(**kw)

    def _config_from(self, overrides) -> GeneratorConfig:
        kw = {}
        for f in fields(GeneratorConfig):
            v = self._value(f.name, overrides)
            kw[f.name] = bool(v) if f.name == "closed_loop" else float(v)
        return GeneratorConfig(**kw)

    def _loop_config_from(self, overrides) -> LoopConfig:
        return LoopConfig(**{field: float(self._value(name, overrides)) for name, (field, _, _) in _LOOP.items()})

    def _validate_params(self, plist):
        ov = {p.name: p.value for p in plist}
        gait_names = {f.name for f in fields(GaitParams)}
        if gait_names & set(ov):
            base = self._gen.params if self._gen is not None else None
            try:
                Gait(self._gait_params_from(ov, base))
            except (GaitError, TypeError) as e:
                self.get_logger().warn(f"parameter change rejected: {e}")
                return SetParametersResult(successful=False, reason=str(e))
        return SetParametersResult(successful=True)

    def _apply_params(self, plist):
        ov = {p.name: p.value for p in plist}
        gait_names = {f.name for f in fields(GaitParams)}
        self._config = self._config_from({})
        self._loop_config = self._loop_config_from({})
        if self._gen is not None:
            self._gen.config = self._config
            self._gen.loop.config = self._loop_config
        if "closed_loop" in ov:
            self.get_logger().info(f"closed loop {'on' if ov['closed_loop'] else 'off: feedforward only'}")
            self._publish_envelope()
        if "rate_hz" in ov:
            self._make_timer()
        if "frame_id" in ov:
            self._frame_id = ov["frame_id"]
            self._curves_cdr = self._curves_template(self._frame_id)
        if gait_names & set(ov):
            if self._gen is None:
                self._initial = self._gait_params_from({})
            else:
                before = self._gen.params
                p = self._gait_params_from(ov, before)
                try:
                    self._gen.command(p, self._now())
                    self.get_logger().info(f"parameters changed: {describe_changes(before, p)}")
                except GaitError as e:      # validated before, so only a race could land here
                    self.get_logger().error(f"parameter change could not be applied: {e}")

    def _make_timer(self):
        if self._timer is not None:
            self.destroy_timer(self._timer)
        rate = float(self.get_parameter("rate_hz").value)
        self._next_ns = None
        self._timer = self.create_timer(1.0 / rate, self._tick)
        self._check_rate_bound()

    def _check_rate_bound(self):
        if self._gen is None:
            return
        rate = float(self.get_parameter("rate_hz").value)
        need = self._gen.current_gait.max_bending_rate() / rate
        if need > self._config.max_change_per_sample_rad:
            self.get_logger().warn(
                f"the gait itself changes up to {need:.3f} rad per sample at {rate:g} Hz, above "
                f"max_change_per_sample_rad = {self._config.max_change_per_sample_rad:g}: the limiter will "
                f"shrink the trajectory; raise rate_hz or the bound")

    # -- helpers ------------------------------------------------------------------
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _generator(self, t) -> GaitGenerator:
        if self._gen is None:
            self._gen = GaitGenerator(self._initial, self._config, t0=t,
                                      start_standing=bool(self.get_parameter("start_standing").value),
                                      gait_map=self._map, loop_config=self._loop_config)
            self._check_rate_bound()
        return self._gen

    def _drain(self):
        if self._gen is not None:
            for e in self._gen.events:
                self.get_logger().info(e)
            self._gen.events.clear()

    # -- callbacks ----------------------------------------------------------------
    def _holding(self) -> bool:
        """True while the start is held for limb_curves subscribers (parameter wait_for_subscribers)."""
        if self._wait_for <= 0:
            return False
        have = self._pub.get_subscription_count()
        # and until the clock runs: a sim in lockstep first steps the start pose's period and sends
        # /clock when it waits for the first sample, so that sample is always applied at the same time
        ticking = self.get_clock().now().nanoseconds > 0
        if (have < self._wait_for or not ticking) and time.monotonic() < self._wait_until:
            return True
        if have < self._wait_for:
            self.get_logger().warn(f"publishing with {have} of {self._wait_for} limb_curves subscribers "
                                   f"(wait_timeout_s passed)")
        else:
            self.get_logger().info(f"{have} limb_curves subscriber(s): publishing")
        self._wait_for = 0
        return False

    def _poll_subscribers(self):
        if not self._holding():
            self.destroy_timer(self._wait_timer)
            self._wait_timer = None
            if self._next_ns is None:
                # the grid starts at the period boundary at or before the clock (t = 0 at a held start),
                # whatever the timer's state: the samples are the same in every run
                period_ns = int(round(1e9 / float(self.get_parameter("rate_hz").value)))
                now_ns = self.get_clock().now().nanoseconds
                self._next_ns = self._grid0_ns = (now_ns // period_ns) * period_ns
            self._tick()            # the samples due now (the clock may not move until they are out)

    def _tick(self):
        """Publish every sample of the fixed grid t_n = t_0 + n / rate_hz that is due.

        Due: stamped at most ``horizon_s`` (plus half a period, for timer
        jitter) after the current clock reading. With a horizon the samples
        go out in blocks of about half the horizon, on fixed block boundaries
        of the grid: a block is computed in one vectorised call (one sample
        costs nearly as much as ten) and published in one burst (one wake-up
        of every subscriber instead of ten), and which samples share a block
        does not depend on the timing of the run. The timer fires about once
        per period; when the process was held up (CPU load) the missed
        samples are published now (up to 20 samples or 0.2 s of them,
        whichever is more, and at least the horizon), so the stream keeps its
        rate and every sample its own time. After a longer stall, or when the
        clock jumps backwards, the grid restarts at the current time (logged).
        """
        if self._wait_for > 0:
            return                  # held start: _poll_subscribers publishes once they are matched
        t_rx = self._clock_rx_ns
        now_ns = self.get_clock().now().nanoseconds
        period_ns = int(round(1e9 / float(self.get_parameter("rate_hz").value)))
        horizon_ns = int(round(1e9 * float(self.get_parameter("horizon_s").value)))
        block = max(1, int(round(0.5 * horizon_ns / period_ns)))
        nxt = self._next_ns
        max_lag_ns = max(self._MAX_BURST * period_ns, self._MAX_LAG_NS, horizon_ns + (block + 2) * period_ns)
        last = self._last_tick_ns
        if nxt is None or (last is not None and now_ns < last) or now_ns + horizon_ns - nxt > max_lag_ns:
            if nxt is not None:
                back = last is not None and now_ns < last
                self.get_logger().warn(f"sample grid restarted (clock {'jumped back' if back else 'stalled'}"
                                       f" by {abs(now_ns - (last if back else nxt)) * 1e-9:.3f} s)")
            nxt = self._grid0_ns = self._timer_boundary_ns(now_ns, period_ns)
        self._last_tick_ns = now_ns
        due_until = now_ns + horizon_ns + period_ns // 2
        if nxt <= due_until:
            # up to the end of the block that holds the last due sample
            k_last = (due_until - self._grid0_ns) // period_ns
            k_end = (k_last // block + 1) * block
            stamps = list(range(nxt, self._grid0_ns + k_end * period_ns, period_ns))
            self._generator(stamps[0] * 1e-9).prefetch([t * 1e-9 for t in stamps])
            for t_ns in stamps:
                t_pub = time.monotonic_ns()     # before: a subscriber woken by the publish may run first
                self._publish_sample(t_ns)
                if self._trace is not None:
                    self._trace.add("pub", t_ns, now_ns, t_rx[1] if t_rx and t_rx[0] == now_ns else 0, t_pub)
            nxt = stamps[-1] + period_ns
        self._next_ns = nxt

    def _timer_boundary_ns(self, now_ns: int, period_ns: int) -> int:
        """The timer's due time that this firing serves (<= now): the grid's origin.

        Putting the samples on the timer's own grid means that sample t_n is
        published at the first clock reading >= t_n. A consumer that waits for
        the sample of its current time (the sim's ``lockstep``) therefore
        always gets it; with the grid started at the first clock reading
        instead, a sample could fall up to a period after the timer's next
        due time and a waiting sim would never reach that due time.
        """
        try:
            ttnc = self._timer.time_until_next_call()
        except Exception:  # pragma: no cover - timer gone
            ttnc = None
        if ttnc is None or not 0 < ttnc <= period_ns:
            return now_ns
        return now_ns + ttnc - period_ns

    _MAX_BURST = 20            # samples, or
    _MAX_LAG_NS = 200_000_000  # 0.2 s, whichever is longer

    def _on_clock_jump(self, jump):
        self._clock_rx_ns = (self.get_clock().now().nanoseconds, time.monotonic_ns())

    def on_shutdown(self):
        """run_node's hook: write the trace."""
        if self._trace is not None:
            self._trace.close()
            self._trace = None

    @staticmethod
    def _curves_template(frame_id: str) -> CdrTemplate:
        """LimbCurves as a CDR template (soft_quad_core.cdr): no message object per sample."""
        m = LimbCurves()
        m.header.frame_id = frame_id
        return CdrTemplate(m, ["theta", "phi", "phase"], ["stance"])

    def _publish_sample(self, t_ns: int):
        t = t_ns * 1e-9
        gen = self._generator(t)
        theta, phi, stance, phase = gen.step(t)
        self._drain()
        f64 = np.empty(11)
        f64[:5], f64[5:10], f64[10] = theta, phi, phase
        self._pub.publish(self._curves_cdr.serialize(t_ns, f64, np.asarray(stance, dtype=bool)))

    # -- refusals and clamps: throttled warnings, one diagnostic per new set of reasons ----------
    def _warn(self, key: str, text: str) -> None:
        """A warning, at most once per WARN_PERIOD_S per reason (``key``; "invalid": the text without numbers)."""
        if key == "invalid":
            key = "invalid:" + re.sub(r"[-+]?[0-9][0-9.e+-]*", "#", text)
        now = time.monotonic()          # wall time: limits how often a person is warned
        if now - self._warned.get(key, -math.inf) >= WARN_PERIOD_S:
            self._warned[key] = now
            self.get_logger().warn(text)

    def _diagnose(self, reasons: tuple, requested: tuple, accepted: tuple | None) -> None:
        keys = tuple(k for k, _ in reasons)
        if keys == self._diag_keys:
            return
        self._diag_keys = keys
        st = DiagnosticStatus()
        st.name = f"{self.get_name()}: cmd_vel"
        st.hardware_id = self.get_name()
        if reasons:
            st.level = DiagnosticStatus.WARN
            st.message = "; ".join(m for _, m in reasons)
        else:
            st.level = DiagnosticStatus.OK
            st.message = "cmd_vel inside the envelope"
        st.values = [KeyValue(key="reasons", value=",".join(keys) or "none"),
                     KeyValue(key="requested_linear_x_mps", value=f"{requested[0]:.6g}"),
                     KeyValue(key="requested_angular_z_rad_s", value=f"{requested[1]:.6g}")]
        if accepted is not None:
            st.values += [KeyValue(key="accepted_linear_x_mps", value=f"{accepted[0]:.6g}"),
                          KeyValue(key="accepted_angular_z_rad_s", value=f"{accepted[1]:.6g}")]
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [st]
        self._diag_pub.publish(arr)

    def _publish_envelope(self) -> None:
        e = self._map.envelope
        m = GaitEnvelope()
        m.header.stamp = self.get_clock().now().to_msg()
        m.header.frame_id = self._frame_id
        m.engine, m.source = e.engine, e.source
        m.closed_loop = bool(self.get_parameter("closed_loop").value)
        m.max_forward_speed_mps = float(e.max_forward_speed_mps)
        m.min_forward_speed_mps = float(e.min_forward_speed_mps)
        m.max_backward_speed_mps = float(e.max_backward_speed_mps)
        m.min_backward_speed_mps = float(e.min_backward_speed_mps)
        m.speed_mps = [float(v) for v in e.speeds_mps]
        m.max_yaw_rate_rad_s = [float(v) for v in e.max_yaw_rate_rad_s]
        m.min_yaw_rate_rad_s = [float(v) for v in e.min_yaw_rate_rad_s]
        m.min_turn_radius_m = [float(e.tightest_radius_m(i)) for i in range(len(e.speeds_mps))]
        m.backward_speed_mps = [float(v) for v in e.backward_speeds_mps]
        m.backward_max_yaw_rate_rad_s = [float(v) for v in e.backward_max_yaw_rate_rad_s]
        m.backward_min_yaw_rate_rad_s = [float(v) for v in e.backward_min_yaw_rate_rad_s]
        self._env_pub.publish(m)

    def _on_cmd_vel(self, msg: Twist):
        t = self._now()
        gen = self._generator(t)
        req = (float(msg.linear.x), float(msg.angular.z))
        try:
            before = gen.params
            vc = gen.cmd_vel(req[0], req[1], t)
        except CommandError as e:
            self._warn(e.key, f"cmd_vel refused, keeping the last valid gait: {e}")
            self._diagnose(((e.key, f"refused: {e}"),), req, None)
            return
        except GaitError as e:      # pragma: no cover - the map's gaits are valid
            self._warn("invalid", f"cmd_vel refused, keeping the last valid gait: {e}")
            return
        reasons = vc.clamp.reasons if vc.clamp is not None else ()
        for key, text in reasons:
            self._warn(key, f"cmd_vel clamped to the envelope: {text}")
        self._diagnose(reasons, req, (vc.speed_mps, vc.yaw_rate_rad_s))
        out = TwistStamped()
        out.header.stamp = self.get_clock().now().to_msg()
        out.header.frame_id = self._frame_id
        out.twist.linear.x, out.twist.angular.z = float(vc.speed_mps), float(vc.yaw_rate_rad_s)
        self._accepted_pub.publish(out)
        if gen.params != before:
            what = "stand" if vc.stand else (
                f"{vc.speed_mps:+.3f} m/s, {vc.yaw_rate_rad_s:+.3f} rad/s (map predicts {vc.predicted[0]:+.3f} m/s, "
                f"{vc.predicted[1]:+.3f} rad/s)")
            self.get_logger().info(f"cmd_vel {what}: {describe_changes(before, gen.params)}")

    def _on_gait_command(self, msg: GaitCommand):
        t = self._now()
        gen = self._generator(t)
        try:
            before = gen.params
            p, note = gen.gait_command(t, gait=int(msg.gait), frequency_hz=float(msg.frequency_hz),
                                       turn_radius_m=float(msg.turn_radius_m),
                                       stride_radius_m=float(msg.stride_radius_m),
                                       duty_cycle=float(msg.duty_cycle), x_d_m=float(msg.x_d_m),
                                       delta_t_s=float(msg.delta_t_s), omega_d_rad=float(msg.omega_d_rad))
        except CommandError as e:
            self._warn(e.key, f"gait_command refused, keeping the last valid gait: {e}")
            return
        except GaitError as e:
            self._warn("invalid", f"gait_command refused, keeping the last valid gait: {e}")
            return
        if p != before:
            self.get_logger().info(f"gait_command: {describe_changes(before, p)}" + (f" ({note})" if note else ""))

    def _on_odom(self, raw: bytes):
        """nav_msgs/Odometry, serialised: its stamp and pose (soft_quad_core.cdr.read_stamped_f64)."""
        try:
            stamp_ns, (x, y, _z, qx, qy, qz, qw) = read_stamped_f64(raw, 7, strings_after_header=1)
        except ValueError as e:
            self._warn("odom", f"odometry on '{self._odom_topic}' not readable: {e}")
            return
        t = stamp_ns * 1e-9
        if t <= 0.0:
            t = self._now()
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        if not all(math.isfinite(v) for v in (x, y, yaw)):
            self._warn("odom", f"odometry on '{self._odom_topic}' has a non-finite pose: ignored")
            return
        self._odom_last = self._now()
        if self._odom_state != "live":
            loop = self.get_parameter("closed_loop").value
            c = self._loop_config
            self.get_logger().info(
                f"odometry on '{self._odom_topic}': " + (
                    f"closed loop on (gains {c.gain_speed:g} speed, {c.gain_yaw:g} yaw per cycle)" if loop
                    else "closed_loop is false, feedforward only"))
            self._odom_state = "live"
        if self._gen is None:
            return
        self._gen.odometry(t, x, y, yaw)
        self._drain()

    def _check_odom(self):
        if self._odom_state == "live" and self._odom_last is not None:
            age = self._now() - self._odom_last
            if age > float(self.get_parameter("odom_timeout_s").value):
                self._odom_state = "lost"
                self.get_logger().warn(f"no odometry on '{self._odom_topic}' for {age:.1f} s: feedforward only "
                                       f"until it comes back")
                if self._gen is not None:
                    self._gen.loop.restart_window()


def main(args=None) -> int:
    return run_node(GaitGeneratorNode, "gait_generator", args)


if __name__ == "__main__":
    sys.exit(main())
