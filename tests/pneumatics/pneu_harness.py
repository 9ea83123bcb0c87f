"""In-test ROS side for the pneumatics DDS tests: publishes LimbCurves, records everything."""
from __future__ import annotations

import time

from rclpy.executors import SingleThreadedExecutor

#: history depth of the harness's publisher and subscriptions (more than any test sends)
DEPTH = 1000


class Harness:
    def __init__(self, ctx, name="pneu_test"):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import FluidPressure

        from soft_quad_msgs.msg import LimbCurves, PmaPressures, RegulatorVoltages, SupplyFlow

        self.LimbCurves = LimbCurves
        self.node = rclpy.create_node(name, context=ctx)
        self.ex = SingleThreadedExecutor(context=ctx)
        self.ex.add_node(self.node)
        # depths: a test may publish a burst of commands faster than a loaded node takes them, and a
        # keep-last writer drops its oldest unacknowledged samples once its history is full
        self.pub = self.node.create_publisher(LimbCurves, "limb_curves", DEPTH)
        self.volts, self.press, self.diags, self.supply_p, self.supply_q = [], [], [], [], []
        n = self.node
        n.create_subscription(RegulatorVoltages, "regulator_voltages",
                              lambda m: self.volts.append((time.monotonic(), list(m.voltage), m)), DEPTH)
        n.create_subscription(PmaPressures, "pma_pressures",
                              lambda m: self.press.append((time.monotonic(), list(m.pressure))), DEPTH)
        n.create_subscription(DiagnosticArray, "diagnostics",
                              lambda m: self.diags.append((time.monotonic(), m.status[0])), DEPTH)
        n.create_subscription(FluidPressure, "supply/pressure",
                              lambda m: self.supply_p.append(m.fluid_pressure), DEPTH)
        n.create_subscription(SupplyFlow, "supply/flow", lambda m: self.supply_q.append(m.flow), DEPTH)

    def spin(self, dt):
        end = time.monotonic() + dt
        while True:
            left = end - time.monotonic()
            if left <= 0:
                break
            self.ex.spin_once(timeout_sec=min(left, 0.005))

    def curves(self, theta, phi):
        m = self.LimbCurves()
        m.header.stamp = self.node.get_clock().now().to_msg()
        m.header.frame_id = "base_link"
        m.theta = [float(x) for x in theta]
        m.phi = [float(x) for x in phi]
        return m

    def publish_for(self, seconds, theta, phi, rate_hz=50.0):
        """Publish the same curves at rate_hz for `seconds`; returns monotonic time of the last one."""
        end = time.monotonic() + seconds
        last = None
        while time.monotonic() < end:
            self.pub.publish(self.curves(theta, phi))
            last = time.monotonic()
            self.spin(1.0 / rate_hz)
        return last

    def wait_connected(self, timeout=15.0):
        """The node takes our commands and every one of our subscriptions is matched to it."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if (self.pub.get_subscription_count() > 0 and self.supply_p and self.diags
                    and all(s.get_publisher_count() > 0 for s in self.node.subscriptions)):
                return True
            self.spin(0.05)
        return False

    def spin_until(self, cond, timeout=10.0) -> bool:
        """Spin until ``cond()`` (a loaded node may answer a burst late); returns cond()."""
        end = time.monotonic() + timeout
        while not cond() and time.monotonic() < end:
            self.spin(0.02)
        return cond()

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()
