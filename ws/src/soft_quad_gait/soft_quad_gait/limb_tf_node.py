"""ROS 2 node ``limb_tf``: the commanded limb shapes as ``/tf``, for a robot without a simulator.

On the real robot nothing measures the modules' shape; this node shows the
commanded one. It subscribes ``limb_curves`` (soft_quad_msgs/LimbCurves) and
publishes ``/tf`` (tf2_msgs/TFMessage) with every link of the robot's URDF in
its URDF parent's frame, placed on the constant-curvature arcs of eq. (4)/(5)
(:class:`soft_quad_gait.limb_shape.CurveShape`), stamped with the command's
header stamp, whenever that stamp crosses a multiple of ``tf_period_s``
(default 1/30 s). ``base_link`` is the root: ``odom -> base_link`` is not
known here (it comes from odometry, where there is one).

The URDF: parameter ``urdf_file`` (e.g. written by ``soft_quad_sim urdf >
robot.urdf``); the node then also publishes it on ``robot_description``
(std_msgs/String, reliable, transient-local, depth 1) so that a recorder or a
viewer that joins later gets it. With ``urdf_file`` empty it waits for
``robot_description`` from another node.

Invalid curves (NaN, out of range) are dropped with a throttled warning.
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from soft_quad_core.rosnode import declare, run_node
from soft_quad_core.tfmsg import TfMessageTemplate
from soft_quad_msgs.msg import LimbCurves

from .limb_shape import CurveShape

DESCRIPTION_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)


class LimbTfNode(Node):
    def __init__(self):
        super().__init__("limb_tf")
        declare(self, "urdf_file", "", "the robot's URDF (soft_quad_sim urdf > robot.urdf); also published on "
                "robot_description; '' = take robot_description from another node", read_only=True)
        declare(self, "tf_period_s", 1.0 / 30.0, "publish /tf when the commands' stamps cross a multiple of "
                "this [s]; 0 = for every command", 0.0, 10.0, read_only=True)
        self.tf_period_s = float(self.get_parameter("tf_period_s").value)
        self.shape = None
        self.template = None
        self._tf_index = None
        self._last_warn = 0.0
        self.n_rejected = 0
        self.pub_tf = self.create_publisher(TFMessage, "/tf", 100)
        path = str(self.get_parameter("urdf_file").value)
        if path:
            try:
                text = Path(path).read_text(encoding="utf-8")
            except OSError as e:
                raise ValueError(f"cannot read urdf_file {path!r}: {e}") from None
            self._set_description(text)
            self.pub_description = self.create_publisher(String, "robot_description", DESCRIPTION_QOS)
            self.pub_description.publish(String(data=text))
            self.get_logger().info(f"publishing robot_description from {path}")
        else:
            self.create_subscription(String, "robot_description", self._on_description, DESCRIPTION_QOS)
            self.get_logger().info("waiting for robot_description")
        self.create_subscription(LimbCurves, "limb_curves", self._on_curves, 1000)

    def _set_description(self, text: str) -> None:
        self.shape = CurveShape(text)      # ValueError: not a soft_quad URDF
        self.template = TfMessageTemplate(self.shape.parents, self.shape.links)

    def _on_description(self, msg: String) -> None:
        try:
            self._set_description(msg.data)
            self.get_logger().info(f"robot_description received: {len(self.shape.links)} links")
        except ValueError as e:
            self.get_logger().error(f"robot_description not usable: {e}")

    def _warn_throttled(self, text: str) -> None:
        now = time.monotonic()
        if now - self._last_warn > 1.0:
            self._last_warn = now
            self.get_logger().warning(text)

    def _on_curves(self, msg: LimbCurves) -> None:
        if self.shape is None:
            return
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if self.tf_period_s > 0:
            k = math.floor(stamp_ns * 1e-9 / self.tf_period_s + 1e-6)
            if self._tf_index is not None and k <= self._tf_index and k >= self._tf_index - 1:
                return                 # not yet the next multiple (a stamp far back: a restarted clock)
        try:
            pos, quat = self.shape.transforms(list(msg.theta), list(msg.phi))
            raw = self.template.serialize(stamp_ns, pos, quat)
        except ValueError as e:
            self.n_rejected += 1
            self._warn_throttled(f"limb_curves not shown ({self.n_rejected} so far): {e}")
            return
        if self.tf_period_s > 0:
            self._tf_index = k
        self.pub_tf.publish(raw)


def main(args=None) -> int:
    return run_node(LimbTfNode, "limb_tf", args)


if __name__ == "__main__":
    sys.exit(main())
