"""ROS 2 node ``sim``: the simulated soft quadruped (PyBullet or MuJoCo) on a simulated clock.

Engine: parameter ``engine`` (``pybullet``, the paper's, or ``mujoco``, the
same robot several times faster; '' = the config file's ``engine``, default
pybullet). Both publish the same topics with the same frames and joint names.
Ground: parameter ``terrain``, a spec string (``slope:0.17``, ``rough:0.01``,
:func:`soft_quad_sim.terrain.parse_spec`; '' = the config file's ``terrain``,
default flat). Odometry stays in the world-fixed ``odom`` frame (z up), so on
a slope its pose climbs and pitches with the robot.

Subscribes ``limb_curves`` (soft_quad_msgs/LimbCurves). Publishes ``/clock``
(rosgraph_msgs/Clock) whenever sim time crosses a multiple of
``clock_period_s`` (default 0.01 s, the gait generator's period; 0 = after
every physics step) and whenever the sim waits for a command, and every
``state_every_n_steps`` steps ``odom`` (nav_msgs/Odometry, odom -> base_link,
REP-105; twist in base_link), ``joint_states`` (sensor_msgs/JointState) and
``foot_contacts`` (soft_quad_msgs/FootContacts), written into CDR templates
(:class:`soft_quad_core.cdr.CdrTemplate`, no message objects). With
``state_with_clock`` (the graph's setting) those and ``/tf`` are held and
published in one burst just before the next ``/clock``, each with its own
step's stamp: every subscriber wakes once per clock period instead of once
per message.

Robot model for RViz and Foxglove: ``robot_description`` (std_msgs/String,
reliable, transient-local, depth 1, as robot_state_publisher offers it), the
URDF the engine was built from (:func:`soft_quad_sim.model.build_urdf`),
published once at start-up; ``/tf`` (tf2_msgs/TFMessage) with ``odom ->
base_link`` and every other URDF link in its URDF parent's frame, at the
state's stamps whenever sim time crosses a multiple of ``tf_period_s``
(default 1/30 s: 30 Hz of sim time, every second odom message; 0 = off).
The link poses are the engine's own (``SimEngine.link_poses``), one call and
a few numpy operations per message, serialised into a pre-built CDR
template (:class:`soft_quad_core.tfmsg.TfMessageTemplate`).

Node-private service
``~/reset`` (std_srvs/Trigger; ``/sim/reset`` for the default node name, like
energy_monitor's ``energy_monitor/reset``) puts the robot back into its start pose; the clock keeps
running forward (other nodes on use_sim_time never see time jump back).

The stepping loop runs on the steady (wall) clock: the simulator is the time
source, so it must not wait for /clock itself. ``real_time_factor`` paces
the simulation (1 = real time, 0 = as fast as possible; see
:class:`.lockstep.Pacer`). The loop steps in slices of at most 10 ms of wall
time and hands the executor back in between, so commands and service
calls are served while it runs flat out.

NaN / infinite / out-of-range curves are rejected with a (throttled) warning;
the robot keeps the last valid command.

Commands are applied at the sim time of their header stamp, never before
(a command stamped up to 1 s ahead waits for its time; one further ahead is
not on sim time and is applied on arrival). ``lockstep`` (off by default;
the main job turns it on): the sim also does not step past the time its
commands cover (``lockstep_period_s``), waiting for the controller instead;
the wait ends the moment the covering command arrives (an event, not a
poll); after ``lockstep_timeout_s`` of wall time without a covering command
it steps on with the last one (see :mod:`.lockstep`). This makes a live
run's motion independent of the machine's load. ``end_time_s`` (0 = off;
the main job sets its duration) holds the simulation at that sim time, so
that a run's bag, supply samples and energy end at the same time however
fast it ran.

At exit the node logs ``lockstep profile: {...}`` (JSON: wall time per
physics step, per publish, per command received, the waits for the
controller, how far ahead commands arrived, the achieved real-time factor;
:class:`.lockstep.SimProfile`). ``trace_path`` writes every ``/clock``
published, command received and wait with its CLOCK_MONOTONIC time, for
``benchmarks/graph_speed.py``.

``record_path`` (``.gif``, or
``.mp4`` when imageio-ffmpeg is installed) writes a headless video of the
run (PyBullet: TinyRenderer; MuJoCo: its offscreen renderer, or TinyRenderer
where no OpenGL context can be made), closed on shutdown.
"""
from __future__ import annotations

import json
import math
import sys
import time

import numpy as np
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from soft_quad_core.cdr import CdrTemplate
from soft_quad_core.curves import limb_curves_from_cdr
from soft_quad_core.frames import parent_indices, relative_to_parents
from soft_quad_core.rosnode import declare, drain_subscriptions, run_node
from soft_quad_core.timing import EventTrace
from soft_quad_msgs.msg import FootContacts, LimbCurves

from .config import SimConfig
from .engine import SimError, make_engine, quat_to_matrix
from .lockstep import CommandSchedule, Pacer, SimProfile
from .model import build_urdf
from .terrain import parse_spec

#: QoS of robot_description: what robot_state_publisher offers (a late subscriber still gets it)
DESCRIPTION_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)


#: the float64 fields of odom that change, in the order _publish_state gives them
ODOM_FIELDS = ("pose.pose.position.x", "pose.pose.position.y", "pose.pose.position.z",
               "pose.pose.orientation.x", "pose.pose.orientation.y", "pose.pose.orientation.z",
               "pose.pose.orientation.w", "twist.twist.linear.x", "twist.twist.linear.y", "twist.twist.linear.z",
               "twist.twist.angular.x", "twist.twist.angular.y", "twist.twist.angular.z")


class SimNode(Node):
    def __init__(self):
        super().__init__("sim")

        declare(self, "real_time_factor", 1.0, "sim s per wall s; 0 = as fast as possible", 0.0, 1000.0)
        declare(self, "engine", "", "physics engine: pybullet (the paper's) | mujoco; '' = the config file's",
                read_only=True, choices=("", "pybullet", "mujoco"))
        declare(self, "gui", False, "the engine's GUI (PyBullet GUI, MuJoCo viewer; needs a display)", read_only=True)
        declare(self, "config_file", "", "SimConfig YAML ('' = Table II defaults)", read_only=True)
        declare(self, "terrain", "", "the ground as a spec KIND[:VALUE][,key=value...]: flat | slope:0.17 | "
                "clutter:0.02 | rough:0.01,seed=3 (soft_quad_sim.terrain); '' = the config file's (default flat)",
                read_only=True)
        declare(self, "time_step_s", 1.0 / 240.0, "physics time step [s]", 1e-4, 0.02)
        declare(self, "state_every_n_steps", 4, "publish odom/joint_states/foot_contacts every n steps", 1, 1000)
        declare(self, "actuator_lag_s", 0.0, "first-order actuator lag [s]; 0 = off", 0.0, 10.0)
        declare(self, "control_mode", "", "actuation: position (paper, Sec. IV-B) | spring; '' = the config file's",
                read_only=True)
        declare(self, "wait_for_subscribers", 0,
                "hold the simulation at t = 0 until odom has this many subscribers (e.g. a recorder and the "
                "energy monitor), so nothing misses the start; 0 = start at once", 0, 100, read_only=True)
        declare(self, "wait_for_state_subscribers", 0,
                "with wait_for_subscribers: also hold until joint_states, foot_contacts and /tf each have this "
                "many subscribers (a recorder, which subscribes each topic when it discovers it)", 0, 100,
                read_only=True)
        declare(self, "wait_timeout_s", 30.0,
                "start anyway (with a warning) after waiting this long for subscribers, and in lockstep "
                "for the first limb_curves [s]", 0.0, 3600.0)
        declare(self, "lockstep", False,
                "apply limb_curves at their stamps and wait for the controller instead of "
                "stepping past the sim time its commands cover", read_only=True)
        declare(self, "lockstep_period_s", 0.01,
                "lockstep: sample period of the controller (1 / gait_generator rate_hz) [s]", 1e-4, 1.0)
        declare(self, "lockstep_timeout_s", 1.0,
                "lockstep: step on with the last command after waiting this long (wall) [s]", 0.0, 60.0)
        declare(self, "clock_period_s", 0.01,
                "publish /clock when sim time crosses a multiple of this, and while waiting for a command "
                "(use the fastest sim-time timer's period of the graph); 0 = after every physics step [s]",
                0.0, 1.0, read_only=True)
        declare(self, "end_time_s", 0.0,
                "hold the simulation at this sim time (the main job's --duration-s): no step past it, "
                "/clock stays there, so the bag, the supply samples and the energy end at the same "
                "sim time however fast the run was; 0 = run on [s]", 0.0, 1e9, read_only=True)
        declare(self, "trace_path", "", "write a CSV of every /clock, command and wait with its CLOCK_MONOTONIC "
                "time here at exit ('' = off; benchmarks/graph_speed.py)", read_only=True)
        declare(self, "state_with_clock", False,
                "publish odom, joint_states, foot_contacts and /tf of the steps since the last /clock together, "
                "just before the next /clock (one burst per clock period: each subscriber wakes once per burst); "
                "each keeps its step's stamp. false = each at its step", read_only=True)
        declare(self, "tf_period_s", 1.0 / 30.0,
                "publish /tf (odom -> base_link and every link) when sim time crosses a multiple of this, "
                "with the state messages of that step [s]; 0 = no /tf", 0.0, 10.0, read_only=True)
        declare(self, "record_path", "", "write a video/GIF of the run here ('' = off)", read_only=True)
        declare(self, "record_fps", 15.0, "video frames per simulated second", 1.0, 60.0)
        declare(self, "record_width", 320, "video width [px]", 16, 1920)
        declare(self, "record_height", 240, "video height [px]", 16, 1080)
        gp = self.get_parameter
        cfg_file = gp("config_file").value
        try:
            cfg = SimConfig.from_yaml(cfg_file) if cfg_file else SimConfig()
            cfg.time_step_s = float(gp("time_step_s").value)
            cfg.actuator_lag_s = float(gp("actuator_lag_s").value)
            mode = str(gp("control_mode").value)
            if mode:
                cfg.control_mode = mode
            engine = str(gp("engine").value)
            if engine:
                cfg.engine = engine
            terrain = str(gp("terrain").value).strip()
            if terrain:
                cfg.terrain = parse_spec(terrain)
            cfg.validate()
        except Exception as e:
            raise ValueError(f"bad configuration: {e}") from None
        self.sim = make_engine(cfg, gui=bool(gp("gui").value))
        self.rtf = float(gp("real_time_factor").value)
        self.pacer = Pacer(self.rtf, cfg.time_step_s, max_lag_s=self.MAX_LAG_S)
        self.profile = SimProfile()
        self.every = int(gp("state_every_n_steps").value)
        self.clock_period_s = float(gp("clock_period_s").value)
        self.end_time_s = float(gp("end_time_s").value)
        self._ended = False
        self.add_on_set_parameters_callback(self._on_params)

        self.clock_offset = 0.0      # sim time before the last reset
        self.sim_time = 0.0
        self.n_rejected = 0
        # every command waits for its stamp; lockstep also waits for the commands
        self.lockstep = bool(gp("lockstep").value)
        self.schedule = CommandSchedule(float(gp("lockstep_period_s").value),
                                        float(gp("lockstep_timeout_s").value),
                                        first_timeout_s=float(gp("wait_timeout_s").value))
        self._last_clock_wall = 0.0
        self._last_clock_sent = None       # sim time of the last /clock published
        self._blocked_since = None         # wall time the sim started waiting for a command
        self._first_wait = True            # the wait for the very first command is the controller's start-up
        self._busy = False
        self._last_warn = 0.0
        trace_path = str(gp("trace_path").value)
        self.trace = EventTrace(trace_path) if trace_path else None
        # depth: a controller may send a horizon of samples at once, and a recorder must lose none
        self.pub_clock = self.create_publisher(ClockMsg, "/clock", 1000)
        self.pub_odom = self.create_publisher(Odometry, "odom", 1000)
        self.pub_js = self.create_publisher(JointState, "joint_states", 1000)
        self.pub_fc = self.create_publisher(FootContacts, "foot_contacts", 1000)
        # the state messages as CDR templates (soft_quad_core.cdr): building them as rclpy message
        # objects costs more than publishing them
        odom = Odometry()
        odom.header.frame_id = "odom"
        odom.child_frame_id = "base_link"
        self._odom_cdr = CdrTemplate(odom, ODOM_FIELDS)
        self._js_cdr = None
        self._js_names: list = []
        fc = FootContacts()
        fc.header.frame_id = "base_link"
        self._fc_cdr = CdrTemplate(fc, ["normal_force"], ["in_contact"])
        self._clock_cdr = CdrTemplate(ClockMsg(), stamp="clock")
        self.state_with_clock = bool(gp("state_with_clock").value)
        self._held_state: list = []        # (publisher, bytes) waiting for the next /clock (state_with_clock)
        # raw: the stamp, theta and phi are read from the bytes (soft_quad_core.curves.limb_curves_from_cdr)
        self._sub_curves = self.create_subscription(LimbCurves, "limb_curves", self._on_curves, 1000, raw=True)
        self.pub_description = self.create_publisher(String, "robot_description", DESCRIPTION_QOS)
        self.pub_description.publish(String(data=build_urdf(cfg)))
        self.tf_period_s = float(gp("tf_period_s").value)
        self._tf_index = 0           # the first /tf at t = tf_period_s
        self.pub_tf = None
        if self.tf_period_s > 0:
            from tf2_msgs.msg import TFMessage

            from soft_quad_core.tfmsg import TfMessageTemplate
            self.pub_tf = self.create_publisher(TFMessage, "/tf", 100)
            names = self.sim.link_names
            parents = self.sim.link_parents
            self._tf_parent_idx = parent_indices(names, parents)
            self._tf_template = TfMessageTemplate(["odom"] + parents[1:], names)
        self.create_service(Trigger, "~/reset", self._on_reset)

        self.writer = None
        self.record_path = gp("record_path").value
        self.record_dt = 1.0 / float(gp("record_fps").value)
        self.next_frame_t = 0.0
        if self.record_path:
            self._open_writer()

        wall0 = time.monotonic()
        self.pacer.restart(wall0, 0.0)
        self.wait_for = int(gp("wait_for_subscribers").value)
        self.wait_for_state = int(gp("wait_for_state_subscribers").value)
        self.wait_until = wall0 + float(gp("wait_timeout_s").value)
        if self.wait_for > 0:
            self.get_logger().info(f"holding at t = 0 until odom has {self.wait_for} subscriber(s)")
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.timer = None
        self._make_timer()
        self.get_logger().info(
            f"sim ready: {cfg.engine}, {cfg.control_mode} mode, terrain {cfg.terrain.spec()}, "
            f"dt = {cfg.time_step_s:.5f} s, "
            f"real_time_factor = {self.rtf:g}{', GUI' if self.sim.gui else ''}")

    # -- parameters / inputs -------------------------------------------------
    def _on_params(self, params):
        for p in params:
            if p.name == "real_time_factor":
                v = float(p.value)
                if not (math.isfinite(v) and v >= 0):
                    return SetParametersResult(successful=False, reason="real_time_factor must be >= 0")
                self.rtf = v
                self.pacer.set_rtf(v, time.monotonic(), self.sim_time)
                self._make_timer()
            elif p.name == "state_every_n_steps":
                self.every = int(p.value)
            elif p.name in ("time_step_s", "actuator_lag_s", "record_fps"):
                return SetParametersResult(successful=False, reason=f"{p.name} can only be set at start-up")
        return SetParametersResult(successful=True)

    def _on_curves(self, raw: bytes):
        """limb_curves (LimbCurves, serialised: the stamp, then theta[5] and phi[5])."""
        t0 = time.perf_counter()
        try:
            stamp_ns, th, ph = limb_curves_from_cdr(raw, self.sim.config.phi_max_rad)
        except ValueError as e:
            self.n_rejected += 1
            self._warn_throttled(f"rejected limb_curves ({self.n_rejected} so far), keeping the last "
                                 f"valid command: {e}")
            return
        stamp = stamp_ns * 1e-9
        if stamp > self.sim_time + 1.0:     # not on sim time (e.g. a wall-clock stamp): apply now
            if self.lockstep:
                self._warn_throttled(f"limb_curves stamped {stamp:.3f} s, {stamp - self.sim_time:.1f} s "
                                     f"ahead of sim time: applied on arrival (publish on use_sim_time)")
            stamp = self.sim_time
        self.schedule.push(stamp, (th, ph))
        self.profile.commands += 1
        self.profile.lead.add(stamp - self.sim_time)
        if self.trace is not None:
            self.trace.add("cmd", int(round(stamp * 1e9)), time.monotonic_ns(), int(round(self.sim_time * 1e9)))
        self.profile.receive.add(time.perf_counter() - t0)
        if self._blocked_since is not None and not self._busy:
            self._advance()          # the command the sim was waiting for: go on at once

    def _warn_throttled(self, text: str) -> None:
        now = time.monotonic()          # wall time: limits how often a person is warned
        if now - self._last_warn > 1.0:
            self._last_warn = now
            self.get_logger().warning(text)

    def _on_reset(self, request, response):
        try:
            self.clock_offset = self.sim_time
            self.sim.reset()
            response.success = True
            response.message = f"robot reset to the start pose at sim time {self.sim_time:.3f} s"
        except Exception as e:  # pragma: no cover
            response.success = False
            response.message = f"reset failed: {e}"
        return response

    # -- stepping ------------------------------------------------------------
    def _waiting(self, now: float) -> bool:
        """True while the start is held for subscribers (parameter wait_for_subscribers)."""
        if self.wait_for <= 0:
            return False
        have = self.pub_odom.get_subscription_count()
        state = min(p.get_subscription_count() for p in (self.pub_js, self.pub_fc, self.pub_tf) if p is not None)
        ready = have >= self.wait_for and state >= self.wait_for_state
        if ready and not self._all_matched():
            return True                  # a subscriber of odom has not been matched on all topics yet
        if ready or now > self.wait_until:
            if not ready:
                self.get_logger().warn(f"starting with {have} of {self.wait_for} odom subscribers and {state} of "
                                       f"{self.wait_for_state} on each state topic (wait_timeout_s passed)")
            else:
                self.get_logger().info(f"{have} odom subscriber(s): starting")
            self.wait_for = 0
            self.pacer.restart(now, self.sim_time)  # real-time pacing starts now
            return False
        return True

    def _all_matched(self) -> bool:
        """Every subscription to the sim's topics that the graph knows of is matched to its publisher.

        A recorder subscribes odom, joint_states, foot_contacts and /clock at
        once, but each is matched on its own; a graph that runs several times
        faster than real time would lose the first second of a topic matched
        late.
        """
        for pub in (p for p in (self.pub_odom, self.pub_js, self.pub_fc, self.pub_clock, self.pub_tf) if p is not None):
            if pub.get_subscription_count() < len(self.get_subscriptions_info_by_topic(pub.topic_name)):
                return False
        return True

    #: paced: a loop held up by up to this much sim time catches up (a busy core for a moment), further
    #: behind the pacing restarts (the machine is too slow for real_time_factor) [s]
    MAX_LAG_S = 1.0
    #: longest stretch of stepping [wall s] before the executor gets control back
    SLICE_S = 0.01
    #: while waiting for a command, /clock is sent again this often [wall s] (the controller may have missed it)
    RESEND_S = 0.02
    #: held at end_time_s, /clock is sent again this often [wall s]
    HELD_RESEND_S = 0.1
    #: period of the loop's timer when unpaced [wall s]: shorter than a slice, so the timer is due again
    #: when a slice ends and the loop goes on right after the callbacks that queued up meanwhile
    UNPACED_PERIOD_S = 0.005

    def _make_timer(self):
        """The steady-clock timer that drives the loop: about two ticks per paced step.

        (The EventsExecutor has no guard conditions, so a timer that is
        always due while the sim runs flat out is what hands the executor
        back between slices; waiting for a command costs no poll, the command's
        callback resumes the loop.)
        """
        if self.timer is not None:
            self.destroy_timer(self.timer)
        period = self.UNPACED_PERIOD_S
        if self.rtf > 0:
            period = min(max(0.5 * self.sim.time_step_s / self.rtf, 0.001), 0.02)
        self.timer = self.create_timer(period, self._advance, clock=self._steady)

    def _advance(self):
        """Step as far as the pacing and the commands allow: the one place where the sim steps.

        Called by the steady timer and by the ``limb_curves`` callback when the
        sim was waiting for that command. Returns after at most ``SLICE_S`` of
        stepping; the timer, due again by then, goes on after the other
        callbacks have been served.
        """
        if self._busy:
            return
        now = time.monotonic()
        if self._ended:
            if now - self._last_clock_wall > self.HELD_RESEND_S:
                self._publish_clock()    # /clock is best effort: a node that missed the last one gets it
            return
        if self._waiting(now):
            return
        n = self.pacer.steps_due(now, self.sim_time)
        end = now + self.SLICE_S
        self._busy = True
        try:
            while n > 0:
                if self._at_end():
                    return
                if not self._may_step(now):
                    # commands that were delivered while this slice ran are still queued: take them
                    # before deciding to wait (no round trip through the executor)
                    if not (drain_subscriptions(self, [self._sub_curves]) and self._may_step(now)):
                        self._wait_for_command(now)
                        return
                if self._blocked_since is not None:
                    if self._first_wait:
                        self.profile.first_wait_s = now - self._blocked_since
                    else:
                        self.profile.wait.add(now - self._blocked_since)
                    self._first_wait = False
                    if self.trace is not None:
                        self.trace.add("wait", int(round(self.sim_time * 1e9)), int(self._blocked_since * 1e9),
                                       int(now * 1e9))
                    self._blocked_since = None
                self._step_once()
                n -= 1
                now = time.monotonic()
                if now > end:
                    return
        finally:
            self._busy = False

    def _at_end(self) -> bool:
        """Has the sim reached ``end_time_s``? Then it holds there, /clock published at that time."""
        if self.end_time_s <= 0 or self.sim_time < self.end_time_s - 1e-9:
            return False
        self._ended = True
        if self._last_clock_sent != self.sim_time:
            self._publish_clock()
        self._flush_state()
        self.get_logger().info(f"end_time_s reached: holding at sim time {self.sim_time:.4f} s")
        return True

    def _may_step(self, now: float) -> bool:
        """May the next step start now? Applies the command due at this sim time."""
        if self.lockstep:
            ok, msg = self.schedule.may_step(self.sim_time, now)
            if msg and self.schedule.suspended:
                self.get_logger().warning(msg)
            elif msg:
                self.get_logger().info(msg)
            if not ok:
                return False
        cmd = self.schedule.due(self.sim_time)
        if cmd is not None:
            self.sim.set_curves(*cmd, validated=True)     # checked in _on_curves
        return True

    def _wait_for_command(self, now: float) -> None:
        """Lockstep: the commands do not cover the next step; make sure the controller knows the sim time."""
        if self._blocked_since is None:
            self._blocked_since = now
        if self._last_clock_sent != self.sim_time or now - self._last_clock_wall > self.RESEND_S:
            self._publish_clock()

    def _emit(self, pub, raw: bytes) -> None:
        """Publish a state message now, or hold it for the next /clock (``state_with_clock``)."""
        if self.state_with_clock:
            self._held_state.append((pub, raw))
        else:
            pub.publish(raw)

    def _flush_state(self) -> None:
        """The state messages held for /clock, in the order of their steps."""
        held, self._held_state = self._held_state, []
        for pub, raw in held:
            pub.publish(raw)

    def _publish_clock(self) -> None:
        self._flush_state()                 # the state up to this time first, then the time itself
        t_ns = time.monotonic_ns()          # before: a subscriber woken by the publish may run first
        self.pub_clock.publish(self._clock_cdr.serialize(int(round(self.sim_time * 1e9))))
        self._last_clock_sent = self.sim_time
        self._last_clock_wall = time.monotonic()
        self.profile.clock_msgs += 1
        if self.trace is not None:
            self.trace.add("clock", int(round(self.sim_time * 1e9)), t_ns, int(self._blocked_since is not None))

    def _step_once(self) -> None:
        t0 = time.perf_counter()
        try:
            self.sim.step(1)
        except SimError as e:
            self.get_logger().error(f"simulation unstable ({e}); resetting the robot")
            self.sim.reset()
        t1 = time.perf_counter()
        prev = self.sim_time
        self.sim_time = self.clock_offset + self.sim.time_s
        self.profile.physics.add(t1 - t0)
        self.profile.stepped(time.monotonic(), self.sim_time)
        published = False
        if self.sim.step_count % self.every == 0:
            self._publish_state()
            published = True
        cp = self.clock_period_s
        if cp <= 0 or math.floor(self.sim_time / cp + 1e-6) > math.floor(prev / cp + 1e-6):
            self._publish_clock()
            published = True
        if published:
            self.profile.publish.add(time.perf_counter() - t1)
        if self.writer is not None and self.sim_time >= self.next_frame_t:
            self._frame()

    def _publish_state(self):
        """odom, joint_states and foot_contacts of this step (CDR templates refilled: no message objects)."""
        stamp_ns = int(round(self.sim_time * 1e9))
        pos, orn = self.sim.base_pose()
        lin, ang = self.sim.base_velocity()
        R = quat_to_matrix(orn)
        # twist in the child frame (REP-105)
        self._emit(self.pub_odom, self._odom_cdr.serialize(
            stamp_ns, np.concatenate([pos, orn, R.T @ np.asarray(lin), R.T @ np.asarray(ang)])))
        names, q, v = self.sim.joint_states()
        if self._js_names != names:
            js = JointState()
            js.name = list(names)
            js.position = [0.0] * len(names)
            js.velocity = [0.0] * len(names)
            self._js_cdr = CdrTemplate(js, ["position", "velocity"])
            self._js_names = list(names)
        self._emit(self.pub_js, self._js_cdr.serialize(stamp_ns, np.concatenate([q, v])))
        c, f = self.sim.foot_contacts()
        self._emit(self.pub_fc, self._fc_cdr.serialize(stamp_ns, f, np.asarray(c, dtype=bool)))
        if self.pub_tf is not None:
            k = math.floor(self.sim_time / self.tf_period_s + 1e-6)
            if k > self._tf_index:
                self._tf_index = k
                self._publish_tf()

    def _publish_tf(self) -> None:
        """odom -> base_link and every link in its parent's frame, stamped with this step's sim time."""
        pos, quat = self.sim.link_poses()
        rel_p, rel_q = relative_to_parents(pos, quat, self._tf_parent_idx)
        try:
            raw = self._tf_template.serialize(int(round(self.sim_time * 1e9)), rel_p, rel_q)
        except ValueError as e:
            self._warn_throttled(f"/tf not published: {e}")
            return
        self._emit(self.pub_tf, raw)

    # -- recording -----------------------------------------------------------
    def _open_writer(self):
        import imageio.v2 as imageio

        from .replay import gif_frame_ms
        path = self.record_path
        try:
            if path.lower().endswith(".gif"):
                self.writer = imageio.get_writer(path, mode="I", duration=gif_frame_ms(1.0 / self.record_dt), loop=0)
            else:
                self.writer = imageio.get_writer(path, fps=1.0 / self.record_dt)
            self.get_logger().info(f"recording to {path}")
        except Exception as e:
            self.get_logger().error(f"cannot record to {path!r} ({e}); use a .gif path (mp4 needs imageio-ffmpeg)")
            self.writer = None

    def _frame(self):
        w = int(self.get_parameter("record_width").value)
        h = int(self.get_parameter("record_height").value)
        try:
            self.writer.append_data(self.sim.render_rgb(w, h))
        except Exception as e:  # pragma: no cover
            self.get_logger().error(f"recording stopped: {e}")
            self.close_writer()
        self.next_frame_t = self.sim_time + self.record_dt

    def close_writer(self):
        if self.writer is not None:
            try:
                self.writer.close()
            finally:
                self.writer = None

    def on_shutdown(self):
        """run_node's hook: the state still held, the profile line (and the trace file) at exit."""
        self._flush_state()
        self.get_logger().info("lockstep profile: " + json.dumps(self.profile.summary(self.pacer)))
        if self.trace is not None:
            self.trace.close()
            self.trace = None

    def destroy_node(self):
        self.close_writer()
        try:
            self.sim.close()
        finally:
            super().destroy_node()


def main(args=None) -> int:
    return run_node(SimNode, "sim", args)


if __name__ == "__main__":
    sys.exit(main())
