"""Node ``energy_monitor``: eq. (26) over the supply sensors, distance, cost of transport.

Subscribes ``supply/pressure`` (sensor_msgs/FluidPressure, absolute Pa; the
gauge value is fluid_pressure - atmospheric_pressure_pa), ``supply/flow``
(SupplyFlow, m^3/s ANR) and ``odom`` (nav_msgs/Odometry, planar path length).
Each flow sample is paired with the pressure sample of the same stamp, or
else with the latest one before it (zero-order hold; a pressure older than
gap_threshold_s is not used), whatever order the two topics' messages arrive
in (energy.SupplyPairer), and fed at the flow message's stamp to
energy.EnergyIntegrator (trapezoid; gaps, out-of-order and invalid samples
counted). A flow waits for its pressure as long as the subscription queue
can hold the pressure behind it (``QUEUE_DEPTH`` samples): a monitor that
falls behind a fast graph may be handed a burst of one topic before the
other, and still pairs every sample. A zero stamp means "unset" and is
replaced by the node clock.

Publishes EnergyState on ``energy`` every 1 / publish_rate_hz of *sample*
time: when a sample at or past the next multiple of that period has been
integrated, stamped with that sample's stamp. Each message therefore holds
the energy up to its stamp, whatever the delivery order or the machine's
load (the main job waits for the message at its end time before it stops
the graph). On wall time (no ``use_sim_time``: the real robot) a timer
publishes at the same rate until the first supply message arrives, so an
idle monitor is visible; on sim time it does not (the supply samples follow
the clock from its start, and a message stamped by the clock could sort
after samples still on their way); ``wait_for_subscribers`` holds the messages, in order, until ``energy``
has that many subscribers (the main job's recorder). ``~/reset`` (std_srvs/Trigger)
zeroes everything and publishes at once. At exit the samples still queued
are integrated and a summary is printed (no message: the bag's last
EnergyState is the one at the last period boundary, the same in every run).
"""
from __future__ import annotations

import math
import sys
import time

from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import FluidPressure
from std_srvs.srv import Trigger

from soft_quad_core.cdr import read_stamped_f64
from soft_quad_core.constants import P_ATM_PA, ROBOT_MASS_KG
from soft_quad_core.rosnode import declare, drain_subscriptions, run_node
from soft_quad_msgs.msg import EnergyState, SupplyFlow

from .energy import CONVENTIONS, EnergyIntegrator, SupplyPairer, cost_of_transport

#: how the inputs are read from their serialised bytes (soft_quad_core.cdr.read_stamped_f64): the stamp and
#: the first float64 fields after the header (and after Odometry's child_frame_id)
_ODOM_XY = dict(count=2, strings_after_header=1)
_VALUE = dict(count=1)


class EnergyMonitorNode(Node):
    #: subscription depth of every input; a flow waits this many samples for its pressure
    QUEUE_DEPTH = 1000

    def __init__(self):
        super().__init__("energy_monitor")
        self.mass_kg = declare(self, "mass_kg", ROBOT_MASS_KG, "Robot mass m for E/(m g d) [kg] "
                               "(default: Table II).", 0.01, 1000.0)
        self.convention = declare(self, "convention", "gauge",
                                  "Energy convention (see soft_quad_pneumatics.energy).",
                                  read_only=True, choices=CONVENTIONS)
        gap = declare(self, "gap_threshold_s", 0.5, "Sample gaps longer than this are not "
                      "integrated, only counted [s].", 1e-3, 60.0, read_only=True)
        self.p_atm = declare(self, "atmospheric_pressure_pa", P_ATM_PA,
                             "Subtracted from FluidPressure (absolute) to get gauge [Pa].",
                             5e4, 1.2e5, read_only=True)
        rate = declare(self, "publish_rate_hz", 10.0, "EnergyState rate [Hz].", 0.1, 1000.0,
                       read_only=True)
        self._wait_for = declare(self, "wait_for_subscribers", 0,
                                 "hold the EnergyState messages (in order) until energy has this many matched "
                                 "subscribers (a recorder), so none misses the first; 0 = at once", 0, 100,
                                 read_only=True)
        self._wait_until = time.monotonic() + declare(
            self, "wait_timeout_s", 30.0, "publish anyway (with a warning) after waiting this long for "
            "subscribers [wall s]", 0.0, 3600.0, read_only=True)     # wall time: a bound on the held start
        self._held: list = []
        self.integ = EnergyIntegrator(self.convention, gap)
        self.distance_m = 0.0
        self._last_xy = None
        self.pairs = SupplyPairer(gap, max_pending=self.QUEUE_DEPTH)
        self.bad_odom = 0
        self.rate_hz = rate
        self._published_k: int | None = None   # sample-time period index of the last message
        self._t_last: float | None = None      # stamp of the last sample integrated [s]
        # depth: the samples may come in bursts (a sim running faster than real time); raw: the few
        # fields needed are read from the bytes (a Python Odometry costs more to build than to deliver)
        d = self.QUEUE_DEPTH
        self.create_subscription(FluidPressure, "supply/pressure", self._on_pressure, d, raw=True)
        self.create_subscription(SupplyFlow, "supply/flow", self._on_flow, d, raw=True)
        self.create_subscription(Odometry, "odom", self._on_odom, d, raw=True)
        self.pub = self.create_publisher(EnergyState, "energy", 100)
        self.srv = self.create_service(Trigger, "~/reset", self._on_reset)
        if self._wait_for > 0:
            self._hold_timer = self.create_timer(0.05, self._flush_held, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._idle_timer = None
        if not self.get_parameter("use_sim_time").value:
            self._idle_timer = self.create_timer(1.0 / rate, self._on_idle_timer)

    def _t(self, stamp_ns: int) -> float:
        return stamp_ns * 1e-9 if stamp_ns > 0 else self.get_clock().now().nanoseconds * 1e-9

    def _on_pressure(self, raw: bytes):
        """supply/pressure (sensor_msgs/FluidPressure, serialised)."""
        self._stop_idle_timer()
        try:
            stamp_ns, (fluid_pressure,) = read_stamped_f64(raw, **_VALUE)
        except ValueError:
            stamp_ns, fluid_pressure = 0, math.nan
        p = fluid_pressure - self.p_atm
        if not math.isfinite(p):
            self.integ.invalid += 1
            return
        self._integrate(self.pairs.pressure(self._t(stamp_ns), p))

    def _on_flow(self, raw: bytes):
        """supply/flow (SupplyFlow, serialised)."""
        self._stop_idle_timer()
        try:
            stamp_ns, (flow,) = read_stamped_f64(raw, **_VALUE)
        except ValueError:
            self.integ.invalid += 1
            return
        self._integrate(self.pairs.flow(self._t(stamp_ns), flow))

    def _integrate(self, pairs) -> None:
        for t, p, q in pairs:
            self.integ.add(t, p, q)
            if self._t_last is None or t > self._t_last:
                self._t_last = t
            k = math.floor(t * self.rate_hz + 1e-6)    # the sample-time period t falls in
            if self._published_k is None or k > self._published_k:
                self._published_k = k
                self._publish(t)

    def _stop_idle_timer(self) -> None:
        if self._idle_timer is not None:
            self.destroy_timer(self._idle_timer)       # the samples drive publishing from now on
            self._idle_timer = None

    def _on_idle_timer(self):
        self._publish(None)

    @property
    def stale_pressure(self) -> int:
        return self.pairs.stale

    def _on_odom(self, raw: bytes):
        """odom (nav_msgs/Odometry, serialised): the planar path length."""
        try:
            _, (x, y) = read_stamped_f64(raw, **_ODOM_XY)
        except ValueError:
            x = y = math.nan
        if not (math.isfinite(x) and math.isfinite(y)):
            self.bad_odom += 1
            return
        if self._last_xy is not None:
            self.distance_m += math.hypot(x - self._last_xy[0], y - self._last_xy[1])
        self._last_xy = (x, y)

    def _on_reset(self, request, response):
        self.integ.reset()
        self.distance_m = 0.0
        self._last_xy = None
        self.pairs.reset()
        self._published_k = None
        self._publish(self._t_last)
        response.success = True
        response.message = "energy, distance and counters reset"
        return response

    def cot(self) -> float:
        """E/(m g d); 0 while the distance is 0 (as EnergyState documents)."""
        if self.distance_m <= 0:
            return 0.0
        return cost_of_transport(self.integ.energy_j, self.mass_kg, self.distance_m)

    def _publish(self, t_s: float | None):
        """EnergyState stamped ``t_s`` (the sample time it holds the energy up to; None = the node clock)."""
        m = EnergyState()
        if t_s is None:
            m.header.stamp = self.get_clock().now().to_msg()
        else:
            ns = int(round(t_s * 1e9))
            m.header.stamp.sec, m.header.stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
        m.header.frame_id = "base_link"
        m.convention = self.convention
        m.energy = float(self.integ.energy_j)
        m.power = float(self.integ.power_w)
        m.distance = float(self.distance_m)
        m.cost_of_transport = float(self.cot())
        m.elapsed = float(self.integ.elapsed_s)
        m.mass = float(self.mass_kg)
        m.gaps = int(self.integ.gaps)
        m.out_of_order = int(self.integ.out_of_order)
        if self._wait_for > 0:
            self._held.append(m)
            self._flush_held()
        else:
            self.pub.publish(m)

    def _flush_held(self) -> None:
        """Held start: publish the messages kept so far once ``energy`` has its subscribers."""
        if self._wait_for <= 0:
            return
        have = self.pub.get_subscription_count()
        if have < self._wait_for and time.monotonic() < self._wait_until:
            return
        if have < self._wait_for:
            self.get_logger().warn(f"publishing with {have} of {self._wait_for} energy subscribers "
                                   f"(wait_timeout_s passed)")
        self._wait_for = 0
        self.destroy_timer(self._hold_timer)
        for m in self._held:
            self.pub.publish(m)
        self._held.clear()

    def on_shutdown(self):
        drain_subscriptions(self)       # samples still queued at the stop count too (in the summary)
        print(self.summary(), flush=True)

    def summary(self) -> str:
        i = self.integ
        return (f"energy_monitor summary ({self.convention} convention, eq. 26): "
                f"E = {i.energy_j:.3f} J over {i.elapsed_s:.3f} s (mean {i.mean_power_w:.3f} W), "
                f"distance {self.distance_m:.3f} m, CoT {self.cot():.4f} (m = {self.mass_kg} kg), "
                f"samples {i.samples}, gaps {i.gaps} ({i.gap_time_s:.3f} s not integrated), "
                f"out_of_order {i.out_of_order}, invalid {i.invalid}, "
                f"flow without fresh pressure {self.stale_pressure}")


def main(args=None) -> int:
    return run_node(EnergyMonitorNode, "energy_monitor", args)


if __name__ == "__main__":
    sys.exit(main())
