"""Node ``pneumatics``: LimbCurves -> PMA pressures -> regulator voltages (+ supply sensors).

Shell only: parameters, message conversion and the watchdog; the maths is in
kinetostatics.py (eqs. 2, 7-9), safety.py, supply.py and backends.py.

Topics (relative): sub ``limb_curves``; pub ``pma_pressures``,
``regulator_voltages``, ``supply/pressure`` (sensor_msgs/FluidPressure,
ABSOLUTE pressure as that message requires: gauge + 101325 Pa),
``supply/flow`` (SupplyFlow, m^3/s ANR), ``diagnostics``.

Timing: a LimbCurves sample is applied at its stamp (node clock), never
before. With real hardware one stamped at or before the node's time is
written on arrival, and one stamped ahead (gait_generator's ``horizon_s``
sends samples early) waits in a queue until the loop timer finds the node
clock past it. With the sim backend everything runs in stamp order on the
node clock: commands at their stamps, the watchdog, and the supply samples
on the fixed grid k / rate_hz, the supply model advancing to each of those
times in turn and no further than the commands received cover (until the
watchdog is due); its output then depends only on
the commands' stamps, not on their delivery or on how often ``/clock``
ticks (``_run_simulated``). A sample stamped more than ``MAX_LEAD_NS`` (60 s)
ahead is not on this node's clock (a wall-time stamp on sim time, say) and
is applied on arrival, with a warning. The pressures and voltages published carry the command's stamp.

Safety behaviour:
* every command goes through safety.check_pressures: never < 0 V or > V(ceiling),
  with the calibration and ceiling in force when it is applied;
* invalid LimbCurves (NaN/inf, phi outside [0, pi]) -> vent all, diagnostic ERROR,
  at once, whatever its stamp; theta is periodic and is wrapped, not rejected;
* watchdog: no valid LimbCurves for ``watchdog_timeout_s`` (node clock) -> 0 V on
  all channels, zero RegulatorVoltages/PmaPressures published, diagnostic WARN;
  the next valid command resumes;
* SIGINT/SIGTERM/shutdown: 0 V written to the backend and a zero
  RegulatorVoltages published (and acknowledged) before the context goes away.
* hard_max_pa is read-only: raising it needs an explicit launch parameter;
  ceiling_pa can change at run time but never above hard_max_pa.
* backend nidaqmx refuses use_sim_time (the watchdog must run on wall time).
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import FluidPressure

from soft_quad_core.cdr import CdrTemplate
from soft_quad_core.constants import P_ATM_PA
from soft_quad_core.curves import limb_curves_from_cdr
from soft_quad_core.rosnode import declare, drain_subscriptions, run_node
from soft_quad_core.timing import StampedQueue
from soft_quad_msgs.msg import LimbCurves, PmaPressures, RegulatorVoltages, SupplyFlow

from .backends import BackendError, NidaqmxBackend, SimBackend
from .command import command_from_curves, validate_curves  # noqa: F401 (re-exported)
from .devices import ITV3050_P_MAX_PA
from .kinetostatics import NUM_PMAS, PneumaticCalibration
from .safety import voltage_ceiling
from .supply import SupplyConfig

_D = PneumaticCalibration()
_S = SupplyConfig()
_OK, _WARN, _ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


def _template(msg, fields) -> CdrTemplate:
    msg.header.frame_id = "base_link"
    return CdrTemplate(msg, fields)


class PneumaticsNode(Node):
    #: a sample stamped further ahead of the node clock than this [ns] is not on the node's clock
    #: (generous: a node that falls behind a fast graph sees its clock lag the commands it takes)
    MAX_LEAD_NS = 60_000_000_000
    #: the sim backend publishes the supply samples a jump of the clock skipped, up to this many [ns]
    #: (a node starved of CPU for a moment sees the clock of a fast graph jump by a second or more)
    MAX_CATCH_UP_NS = 10_000_000_000
    #: the supply model is not stepped over less than this [ns] (the step is merged into the next one)
    MIN_STEP_NS = 1_000

    def __init__(self):
        super().__init__("pneumatics")
        self.backend_name = declare(self, "backend", "sim", "Hardware backend.", read_only=True,
                                    choices=("sim", "nidaqmx"))
        self.rate_hz = declare(self, "rate_hz", 100.0, "Watchdog/sensor loop rate [Hz].", 1.0, 1000.0,
                               read_only=True)
        self.watchdog_s = declare(self, "watchdog_timeout_s", 0.25,
                                  "Vent all PMAs if no limb_curves for this long [s].", 0.01, 10.0)
        self.hard_max = declare(self, "hard_max_pa", _D.hard_max_pa,
                                "Hard pressure maximum [Pa gauge]; the ceiling can never exceed it. "
                                "Read-only: raise it explicitly at launch.", 0.0, ITV3050_P_MAX_PA,
                                read_only=True)
        ceiling = declare(self, "ceiling_pa", _D.ceiling_pa, "Pressure ceiling [Pa gauge].",
                          0.0, ITV3050_P_MAX_PA)
        area = declare(self, "effective_area_m2", _D.effective_area_m2,
                       "Effective PMA area A of eq. (8) [m^2] (calibration, see kinetostatics).",
                       1e-6, 1e-2)
        base = declare(self, "baseline_pressure_pa", _D.baseline_pressure_pa,
                       "Pressure of all PMAs of a straight module [Pa gauge].", 0.0, ITV3050_P_MAX_PA)
        kb = declare(self, "bending_stiffness_nm_per_rad", _D.bending_stiffness_nm_per_rad,
                     "K_b of eq. (9) [N*m/rad].", 1e-3, 100.0)
        radius = declare(self, "radius_m", _D.radius_m, "PMA radius r [m].", 1e-3, 0.2)
        self._wait_for = declare(self, "wait_for_subscribers", 0,
                                 "sim backend: publish nothing until supply/flow and supply/pressure each have "
                                 "this many matched subscribers and every subscriber the graph knows of is "
                                 "matched (the energy "
                                 "monitor, a recorder); commands received meanwhile are applied at their "
                                 "stamps afterwards; 0 = at once", 0, 100, read_only=True)
        wait_timeout = declare(self, "wait_timeout_s", 30.0, "go on anyway (with a warning) after waiting this "
                               "long for subscribers [wall s]", 0.0, 3600.0, read_only=True)
        self.cal = PneumaticCalibration(area, base, ceiling, self.hard_max, kb, radius)
        self.add_on_set_parameters_callback(self._on_set_parameters)

        use_sim_time = self.get_parameter("use_sim_time").value
        if self.backend_name == "nidaqmx":
            if use_sim_time:
                raise BackendError("backend 'nidaqmx' refuses use_sim_time:=true: the watchdog "
                                   "of real hardware must run on wall time")
            self.backend = NidaqmxBackend(
                declare(self, "ao_channels", "Dev1/ao0:14", "15 AO channels, order FR1..B3.",
                        read_only=True),
                declare(self, "ai_pressure_channel", "Dev2/ai0", "AI channel of the PSE530.",
                        read_only=True),
                declare(self, "ai_flow_channel", "Dev2/ai1", "AI channel of the PFM711.",
                        read_only=True),
                declare(self, "ai_sample_rate_hz", 1000.0, "AI sample clock [Hz].", 1.0, 1.25e6,
                        read_only=True),
                declare(self, "ai_terminal_config", "DEFAULT", "AI terminal configuration.",
                        read_only=True, choices=("DEFAULT", "RSE", "NRSE", "DIFF", "PSEUDO_DIFF")))
        else:
            cfg = SupplyConfig(
                tau_fill_s=declare(self, "tau_fill_s", _S.tau_fill_s, "Fill time constant [s].",
                                   1e-3, 5.0, read_only=True),
                tau_exhaust_s=declare(self, "tau_exhaust_s", _S.tau_exhaust_s,
                                      "Exhaust time constant [s].", 1e-3, 5.0, read_only=True),
                dead_time_s=declare(self, "dead_time_s", _S.dead_time_s, "Dead time [s].", 0.0, 1.0,
                                    read_only=True),
                supply_pressure_pa=declare(self, "supply_pressure_pa", _S.supply_pressure_pa,
                                           "Compressor pressure [Pa gauge].", 1e3, 2e6, read_only=True),
                droop_pa_per_m3s=declare(self, "droop_pa_per_m3s", _S.droop_pa_per_m3s,
                                         "Supply droop with flow [Pa/(m^3/s)].", 0.0, 1e10,
                                         read_only=True))
            self.backend = SimBackend(cfg)

        # depth: the sim backend publishes in bursts (a horizon of commands, the samples of a clock
        # jump), and a recorder must lose none of them
        self.pub_p = self.create_publisher(PmaPressures, "pma_pressures", 1000)
        self.pub_v = self.create_publisher(RegulatorVoltages, "regulator_voltages", 1000)
        self.pub_sp = self.create_publisher(FluidPressure, "supply/pressure", 1000)
        self.pub_sq = self.create_publisher(SupplyFlow, "supply/flow", 1000)
        self.pub_diag = self.create_publisher(DiagnosticArray, "diagnostics", 10)
        # depth: a horizon of samples can arrive at once; raw: theta and phi are read from the bytes
        self.sub = self.create_subscription(LimbCurves, "limb_curves", self._on_curves, 1000, raw=True)
        # the published messages as CDR templates (soft_quad_core.cdr): no message objects per sample
        self._cdr_p = _template(PmaPressures(), ["pressure"])
        self._cdr_v = _template(RegulatorVoltages(), ["voltage"])
        self._cdr_sp = _template(FluidPressure(), ["fluid_pressure"])
        self._cdr_sq = _template(SupplyFlow(), ["flow"])
        self.pending = StampedQueue(eps=0)       # samples received ahead of their stamps, keyed by stamp [ns]
        self.simulated = self.backend_name == "sim"   # the backend is a model: advance it on the stamps
        self._period_ns = int(round(1e9 / self.rate_hz))
        self._next_sample_ns: int | None = None
        self._latest_stamp_ns: int | None = None     # newest command stamp received (sim backend)
        self._draining = False
        self._first_run_ns: int | None = None
        self._model_ns: int | None = None   # node-clock time [ns] the backend's state is at
        self._flow_acc = [0.0, 0.0]         # ANR volume [m^3] and time [s] since the last supply sample
        self._supply_p = math.nan
        self._last_lead_warn = 0.0
        self._wait_until = time.monotonic() + wait_timeout    # wall time: a bound on the held start

        self.last_cmd_ns = None            # node-clock time [ns] of the last valid command
        self.vented = True
        self.state = (_WARN, "waiting for limb_curves (all PMAs vented)")
        self.commands = 0
        self.rejected = 0
        self._last_diag_ns: int | None = None   # node-clock time of the last diagnostic
        self.timer = self.create_timer(1.0 / self.rate_hz, self._tick)
        self._publish_voltages(np.zeros(NUM_PMAS), np.zeros(NUM_PMAS))
        self.get_logger().info(
            f"pneumatics up: backend={self.backend_name}, ceiling={self.cal.ceiling_pa:.0f} Pa "
            f"(V={voltage_ceiling(self.cal.ceiling_pa, self.hard_max):.3f} V), hard max "
            f"{self.hard_max:.0f} Pa, watchdog {self.watchdog_s:.3f} s")

    # --- parameters ---
    def _on_set_parameters(self, params):
        kw = dict(effective_area_m2=self.cal.effective_area_m2,
                  baseline_pressure_pa=self.cal.baseline_pressure_pa, ceiling_pa=self.cal.ceiling_pa,
                  hard_max_pa=self.hard_max,
                  bending_stiffness_nm_per_rad=self.cal.bending_stiffness_nm_per_rad,
                  radius_m=self.cal.radius_m)
        names = {"ceiling_pa", "effective_area_m2", "baseline_pressure_pa",
                 "bending_stiffness_nm_per_rad", "radius_m"}
        wd = None
        for p in params:
            if p.name in names:
                kw[p.name] = float(p.value)
            elif p.name == "watchdog_timeout_s":
                wd = float(p.value)
        try:
            cal = PneumaticCalibration(**kw)
        except ValueError as e:
            return SetParametersResult(successful=False, reason=str(e))
        self.cal = cal
        if wd is not None:
            self.watchdog_s = wd
        return SetParametersResult(successful=True)

    # --- commands ---
    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _on_curves(self, raw: bytes):
        """limb_curves (LimbCurves, serialised: the stamp, then theta[5] and phi[5]), validated once here."""
        now = self._now_ns()
        try:                               # invalid input gets the safe state at once, whatever its stamp
            msg = limb_curves_from_cdr(raw)
            stamp = msg[0]
        except ValueError as e:
            self._reject(f"rejected limb_curves: {e}")
            return
        if stamp > now + self.MAX_LEAD_NS:
            t = time.monotonic()           # wall time: limits how often a person is warned
            if t - self._last_lead_warn > 1.0:
                self._last_lead_warn = t
                self.get_logger().warning(
                    f"limb_curves stamped {(stamp - now) * 1e-9:.1f} s ahead of the node clock: not on this "
                    f"clock, applied on arrival (use_sim_time the same as the controller's?)")
            stamp = now
        if self.simulated:
            self.pending.push(stamp, msg)   # in time order with the supply samples
            if self._latest_stamp_ns is None or stamp > self._latest_stamp_ns:
                self._latest_stamp_ns = stamp
            if not self._draining:
                self._run_simulated(now)
        elif stamp > now:
            self.pending.push(stamp, msg)   # sent ahead: the loop applies it at its stamp
        else:
            self._apply(msg, now)

    def _reject(self, reason: str) -> None:
        self.rejected += 1
        self._vent(reason, _ERROR)
        self.get_logger().error(f"{reason}; all PMAs vented", throttle_duration_sec=1.0)

    def _apply(self, msg: tuple, t_ns: int):
        """Command ``msg`` = (stamp [ns], theta, phi; validated on arrival) now, at node-clock time ``t_ns``
        (limited, or vented)."""
        stamp, theta, phi = msg
        res, lengths = command_from_curves(theta, phi, self.cal, self.hard_max, validated=True)
        if res.vented:
            self._reject(res.reason)
            return
        if not self._write(res.voltages, lengths):
            return
        self.commands += 1
        self.last_cmd_ns = t_ns
        if self.vented:
            self.vented = False
            self._set_state(_OK, "commanding")
        self._publish_voltages(res.pressures_pa, res.voltages, stamp)

    def _check_watchdog(self, t_ns: int) -> None:
        if self.last_cmd_ns is not None and not self.vented:
            age = (t_ns - self.last_cmd_ns) * 1e-9
            if age > self.watchdog_s:
                self._vent(f"watchdog: no limb_curves for {age:.3f} s "
                           f"(timeout {self.watchdog_s:.3f} s), all PMAs vented", _WARN, stamp_ns=t_ns)
                self.get_logger().warning(self.state[1])

    def _write(self, v, lengths=None) -> bool:
        try:
            self.backend.write(v, lengths)
            return True
        except Exception as e:  # DAQ errors: go safe and say so
            self.get_logger().error(f"backend write failed: {e}", throttle_duration_sec=1.0)
            try:
                self.backend.vent()
            except Exception:
                pass
            self.vented = True
            self._set_state(_ERROR, f"backend write failed: {e}")
            return False

    def _vent(self, reason: str, level=_WARN, stamp_ns: int | None = None):
        self._write(np.zeros(NUM_PMAS))
        newly = not self.vented or self.state[1] != reason
        self.vented = True
        self.last_cmd_ns = None
        self._publish_voltages(np.zeros(NUM_PMAS), np.zeros(NUM_PMAS), stamp_ns)
        if newly:
            self._set_state(level, reason)

    def _set_state(self, level, message):
        self.state = (level, message)
        self._publish_diag()

    def _publish_voltages(self, p, v, stamp_ns: int | None = None):
        """PmaPressures and RegulatorVoltages, stamped with the command's stamp [ns] (0 or None: now)."""
        if not stamp_ns:
            stamp_ns = self._now_ns()
        self.pub_p.publish(self._cdr_p.serialize(stamp_ns, p))
        self.pub_v.publish(self._cdr_v.serialize(stamp_ns, v))

    def _publish_diag(self):
        level, message = self.state
        st = DiagnosticStatus(level=level, name="pneumatics: regulators", message=message,
                              hardware_id=f"backend:{self.backend_name}")
        st.values = [KeyValue(key="vented", value=str(self.vented)),
                     KeyValue(key="commands", value=str(self.commands)),
                     KeyValue(key="rejected", value=str(self.rejected)),
                     KeyValue(key="ceiling_pa", value=f"{self.cal.ceiling_pa:.0f}"),
                     KeyValue(key="hard_max_pa", value=f"{self.hard_max:.0f}"),
                     KeyValue(key="watchdog_timeout_s", value=f"{self.watchdog_s:.3f}")]
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [st]
        self.pub_diag.publish(arr)
        self._last_diag_ns = self._now_ns()

    # --- loop ---
    def _advance_backend(self, t_ns: int) -> None:
        """Advance the backend to node-clock time ``t_ns``, adding up its flow for the next supply sample."""
        if self._model_ns is None:
            self._model_ns = t_ns - self._period_ns
        step_ns = min(t_ns - self._model_ns, 1_000_000_000)
        if step_ns < self.MIN_STEP_NS:
            return
        self._model_ns = t_ns
        dt = step_ns * 1e-9
        ps, q, _ = self.backend.update(dt)
        self._supply_p = ps
        self._flow_acc[0] += q * dt        # a non-finite reading makes the sample non-finite
        self._flow_acc[1] += dt

    def _publish_supply(self, stamp_ns: int) -> None:
        """One supply sample, stamped ``stamp_ns``: the pressure now and the mean flow since the last sample."""
        if self._flow_acc[1] == 0.0:
            return                         # no time has passed since the last sample
        ps = self._supply_p
        q = self._flow_acc[0] / self._flow_acc[1]
        self._flow_acc = [0.0, 0.0]
        self.pub_sp.publish(self._cdr_sp.serialize(stamp_ns, [float(ps) + P_ATM_PA if math.isfinite(ps) else math.nan]))
        self.pub_sq.publish(self._cdr_sq.serialize(stamp_ns, [float(q) if math.isfinite(q) else math.nan]))

    def _holding(self) -> bool:
        """True while the start is held for subscribers (parameter wait_for_subscribers)."""
        if self._wait_for <= 0:
            return False
        pubs = (self.pub_p, self.pub_v, self.pub_sp, self.pub_sq)
        # both supply topics: the energy monitor pairs them, and the graph's view of a reader that is
        # still being discovered on one topic may lag, so "every known subscriber matched" can hold early
        have = min(self.pub_sq.get_subscription_count(), self.pub_sp.get_subscription_count())
        matched = all(p.get_subscription_count() >= len(self.get_subscriptions_info_by_topic(p.topic_name))
                      for p in pubs)
        if (have < self._wait_for or not matched) and time.monotonic() < self._wait_until:
            return True
        if have < self._wait_for:
            self.get_logger().warn(f"publishing with {have} of {self._wait_for} subscribers on each supply topic "
                                   f"(wait_timeout_s passed)")
        else:
            self.get_logger().info(f"{have} subscriber(s) on each supply topic: publishing")
        self._wait_for = 0
        return False

    def _run_simulated(self, now_ns: int) -> None:
        """The sim backend up to node-clock time ``now_ns``, in time order.

        Commands at their stamps, the watchdog, and the supply samples on the
        fixed grid k / rate_hz: the model advances to each of these times in
        turn (integer nanoseconds). It goes no further than the commands
        received cover (the latest stamp plus one period): a command that
        arrives after the clock has passed its stamp (another process's
        ``/clock`` can overtake it) is still applied at its stamp. Once the
        clock is ``watchdog_timeout_s`` past the latest command, the model
        goes on without commands and the watchdog vents on time. So what the model does and
        publishes depends only on the commands' stamps, not on when they
        arrived nor on how often the clock ticked (one ``/clock`` per 50 ms
        still gives 100 supply samples per second).
        """
        period_ns = self._period_ns
        if self._holding():
            return                                   # the commands wait in the queue, in stamp order
        if not self._draining:
            # commands delivered and not yet handed over (a clock that overtook them): take them first
            self._draining = True
            try:
                drain_subscriptions(self, [self.sub])
            finally:
                self._draining = False
        until = now_ns
        latest = self._latest_stamp_ns
        if latest is not None and now_ns - latest < int(self.watchdog_s * 1e9):
            until = min(now_ns, latest + period_ns)      # wait for the commands still on their way
        if until < 0:
            return
        nxt = self._next_sample_ns
        if nxt is None:
            # the grid starts at the first command (so where it starts does not depend on when the
            # node came up), or after watchdog_timeout_s without any (supply samples of the idle model)
            first = self.pending.next_stamp()
            if first is None:
                if self._first_run_ns is None:
                    self._first_run_ns = now_ns
                if now_ns - self._first_run_ns < int(self.watchdog_s * 1e9):
                    return
                first = until
            nxt = max(-(-first // period_ns), 1) * period_ns      # the first grid time >= first, > 0
        elif until - nxt > self.MAX_CATCH_UP_NS:
            self.get_logger().warning(f"supply samples restarted: the clock jumped {(until - nxt) * 1e-9:.2f} s")
            nxt = -(-until // period_ns) * period_ns          # the first grid time >= until
        try:
            while True:
                for stamp, msg in self.pending.pop_due(min(until, nxt)):
                    t = max(stamp, self._model_ns if self._model_ns is not None else stamp)
                    self._advance_backend(t)
                    self._check_watchdog(t)
                    self._apply(msg, t)
                if nxt > until:
                    break
                self._advance_backend(nxt)
                self._check_watchdog(nxt)
                self._publish_supply(nxt)
                nxt += period_ns
        except Exception as e:
            self.get_logger().error(f"backend update failed: {e}", throttle_duration_sec=1.0)
        self._next_sample_ns = nxt

    def _tick(self):
        now = self.get_clock().now()
        now_ns = now.nanoseconds
        if self.simulated:
            self._run_simulated(now_ns)
        else:
            for _stamp, msg in self.pending.pop_due(now_ns):
                self._apply(msg, now_ns)
            self._check_watchdog(now_ns)
            try:
                self._advance_backend(now_ns)
            except Exception as e:
                self.get_logger().error(f"backend read failed: {e}", throttle_duration_sec=1.0)
                self._supply_p, self._flow_acc = math.nan, [math.nan, 1.0]
            self._publish_supply(now_ns)
        if self._last_diag_ns is None or now_ns - self._last_diag_ns >= 1_000_000_000:
            self._publish_diag()             # once per second of the node clock

    def on_shutdown(self):
        """0 V everywhere, publish it, wait (briefly) until subscribers have it (run_node's hook)."""
        try:
            self.backend.vent()
        except Exception as e:
            self.get_logger().error(f"vent on shutdown failed: {e}")
        self.vented = True
        self._publish_voltages(np.zeros(NUM_PMAS), np.zeros(NUM_PMAS))
        self.state = (_WARN, "shut down, all PMAs vented")
        self._publish_diag()
        try:
            self.pub_v.wait_for_all_acked(rclpy.duration.Duration(seconds=1.0))
        except Exception:
            pass
        try:
            self.backend.close()
        except Exception as e:
            self.get_logger().error(f"backend close failed: {e}")


def main(args=None) -> int:
    return run_node(PneumaticsNode, "pneumatics", args)


if __name__ == "__main__":
    sys.exit(main())
