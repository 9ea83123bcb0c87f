"""foxglove_bridge over a real WebSocket client (the `websockets` package): the foxglove.sdk.v1
handshake (foxglove.websocket.v1 alone is refused by foxglove-sdk 0.30.3), channels for the graph's
topics with their complete ros2msg schemas, CDR messages that deserialise to the values
published, a late subscriber of robot_description gets it (transient-local), an abrupt
disconnect and a bad client message (answered with a status) do not stop the bridge.

The client is tests/foxws.py (it sends again a subscription that foxglove-sdk's advertise race refused)."""
import asyncio
import re
import struct
import threading
import time

import pytest
import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

import foxws
import sqtest

pytestmark = pytest.mark.ros
SDK = "foxglove.sdk.v1"


def _start_bridge(procs, *params):
    """A foxglove_bridge on a free port with these ``name:=value`` parameters: (process, ws:// url)."""
    args = [sqtest.ws_exe("soft_quad_analysis", "foxglove_bridge"), "--ros-args", "-p", "port:=0"]
    for prm in params:
        args += ["-p", prm]
    bridge = procs.spawn(args)
    assert sqtest.wait_for(lambda: "Foxglove WebSocket server on ws://" in procs.output(bridge), timeout=30), \
        procs.output(bridge)
    return bridge, re.search(r"(ws://127\.0\.0\.1:\d+)", procs.output(bridge)).group(1)


def test_bridge_over_websockets(ros_domain, rclpy_context, procs):
    import websockets
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import String

    from soft_quad_analysis import msgdefs
    from soft_quad_msgs.msg import LimbCurves

    node = rclpy.create_node("fox_pub", context=rclpy_context)
    pub_odom = node.create_publisher(Odometry, "odom", 10)
    pub_lc = node.create_publisher(LimbCurves, "limb_curves", 10)
    pub_desc = node.create_publisher(String, "robot_description",
                                     QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                                durability=DurabilityPolicy.TRANSIENT_LOCAL))
    pub_desc.publish(String(data="<robot name='soft_quad'/>"))
    stop = threading.Event()

    def publish():
        k = 0
        while not stop.is_set():
            o = Odometry()
            o.header.frame_id, o.child_frame_id = "odom", "base_link"
            o.pose.pose.position.x = 0.001 * k
            o.pose.pose.position.y = -2.5
            pub_odom.publish(o)
            c = LimbCurves()
            c.theta, c.phi = [0.1 * k % 3, 0, 0, 0, 0], [0.5, 0.4, 0.3, 0.2, 0.1]
            pub_lc.publish(c)
            k += 1
            time.sleep(0.02)
    th = threading.Thread(target=publish, daemon=True)
    th.start()
    bridge, url = _start_bridge(procs, "discovery_period_s:=0.2")
    try:

        async def session():
            # the current protocol, also when a client offers the older one first
            async with websockets.connect(url, subprotocols=["foxglove.websocket.v1", SDK]) as ws:
                assert ws.subprotocol == SDK
                info = await foxws.recv_json(ws, "serverInfo")
                assert info["name"] == "soft_quad"
                ch = await foxws.channels(ws, ["/odom", "/limb_curves", "/robot_description"])
                for topic, typ in (("/odom", "nav_msgs/msg/Odometry"),
                                   ("/limb_curves", "soft_quad_msgs/msg/LimbCurves"),
                                   ("/robot_description", "std_msgs/msg/String")):
                    c = ch[topic]
                    assert (c["encoding"], c["schemaName"], c["schemaEncoding"]) == ("cdr", typ, "ros2msg")
                    assert c["schema"] == msgdefs.full_definition(typ)
                assert "MSG: geometry_msgs/msg/PoseWithCovariance" in ch["/odom"]["schema"]
                assert "/parameter_events" not in ch and "/rosout" not in ch
                await foxws.subscribe(ws, [(1, ch["/odom"]["id"]), (2, ch["/robot_description"]["id"])])
                msgs = await foxws.messages(ws, 1, 5)
                xs = []
                for _t, raw in msgs:
                    o = deserialize_message(raw, Odometry)
                    assert o.header.frame_id == "odom" and o.child_frame_id == "base_link"
                    assert o.pose.pose.position.y == -2.5
                    xs.append(o.pose.pose.position.x)
                assert xs == sorted(xs) and len(set(xs)) == 5
                # the description was published long before anyone subscribed: transient-local
                (_t, raw), = await foxws.messages(ws, 2, 1)
                assert deserialize_message(raw, String).data == "<robot name='soft_quad'/>"
                # a bad message: a status reply, and the connection keeps working
                await ws.send("this is not json")
                st = await foxws.recv_json(ws, "status")
                assert st["level"] == 2 and "Invalid message" in st["message"]
                await foxws.subscribe(ws, [(3, ch["/limb_curves"]["id"])])
                (_t, raw), = await foxws.messages(ws, 3, 1)
                assert list(deserialize_message(raw, LimbCurves).phi) == pytest.approx([0.5, 0.4, 0.3, 0.2, 0.1])
            # abrupt disconnect: the TCP connection dropped without a close handshake
            ws = await websockets.connect(url, subprotocols=[SDK])
            ch = await foxws.channels(ws, ["/odom"])
            await foxws.subscribe(ws, [(9, ch["/odom"]["id"])])
            await foxws.messages(ws, 9, 2)
            ws.transport.abort()
            await asyncio.sleep(0.5)
            # the bridge still serves a new client
            async with websockets.connect(url, subprotocols=[SDK]) as ws2:
                ch = await foxws.channels(ws2, ["/odom"])
                await foxws.subscribe(ws2, [(4, ch["/odom"]["id"])])
                assert len(await foxws.messages(ws2, 4, 3)) == 3
            # foxglove-sdk 0.30.3 does not speak the older subprotocol on its own
            with pytest.raises(websockets.exceptions.InvalidStatus):
                async with websockets.connect(url, subprotocols=["foxglove.websocket.v1"]):
                    pass

        try:
            asyncio.run(asyncio.wait_for(session(), 120))
        except AssertionError as exc:
            raise AssertionError(f"{exc}\nbridge log:\n{procs.output(bridge)}") from None
        assert bridge.poll() is None, procs.output(bridge)
    finally:
        stop.set()
        th.join(5)
        node.destroy_node()
        assert procs.stop(bridge) == 0, procs.output(bridge)


def test_bridge_port_in_use_is_a_clear_error(ros_domain, procs):
    import socket
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(1)
    port = s.getsockname()[1]
    try:
        p = procs.spawn([sqtest.ws_exe("soft_quad_analysis", "foxglove_bridge"), "--ros-args", "-p", f"port:={port}"])
        assert p.wait(30) != 0
        assert f"cannot serve on 127.0.0.1:{port}" in procs.output(p), procs.output(p)
    finally:
        s.close()


def test_bridge_on_sim_time_sends_the_clock(ros_domain, rclpy_context, procs):
    """With use_sim_time the server has the time capability and sends /clock's time to its clients."""
    import websockets
    from rosgraph_msgs.msg import Clock

    node = rclpy.create_node("fox_clock", context=rclpy_context)
    pub = node.create_publisher(Clock, "/clock", 10)
    stop = threading.Event()

    def publish():
        k = 0
        while not stop.is_set():
            c = Clock()
            c.clock.sec, c.clock.nanosec = 100 + k // 50, (k % 50) * 20_000_000
            pub.publish(c)
            k += 1
            time.sleep(0.01)
    th = threading.Thread(target=publish, daemon=True)
    th.start()
    bridge, url = _start_bridge(procs, "use_sim_time:=true")
    try:

        async def session():
            async with websockets.connect(url, subprotocols=[SDK]) as ws:
                info = await foxws.recv_json(ws, "serverInfo")
                assert "time" in info["capabilities"]
                times = []
                while len(times) < 5:
                    m = await asyncio.wait_for(ws.recv(), 20)
                    if isinstance(m, bytes) and m[0] == 0x02:
                        times.append(struct.unpack_from("<Q", m, 1)[0])
                return times
        times = asyncio.run(asyncio.wait_for(session(), 60))
        assert times == sorted(times) and all(100 * 10**9 <= t < 200 * 10**9 for t in times), times
        assert all(t % 20_000_000 == 0 for t in times)
    finally:
        stop.set()
        th.join(5)
        node.destroy_node()
        assert procs.stop(bridge) == 0, procs.output(bridge)


def test_bridge_subscribed_before_the_publisher_still_gets_the_latched_description(ros_domain, rclpy_context,
                                                                                    procs):
    """A client subscribes to robot_description while the graph knows only a reader of it; the
    transient-local publisher comes later: the bridge re-matches its QoS at the next discovery
    poll and the client gets the description."""
    import websockets
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import String

    node = rclpy.create_node("fox_late", context=rclpy_context)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(String, "robot_description", lambda _m: None, latched)   # the topic exists, no publisher
    bridge, url = _start_bridge(procs, "discovery_period_s:=0.2")
    try:

        def bridge_sub():
            subs = [i for i in node.get_subscriptions_info_by_topic("/robot_description")
                    if i.node_name == "foxglove_bridge"]
            return subs[0].qos_profile if len(subs) == 1 else None

        async def session():
            async with websockets.connect(url, subprotocols=[SDK]) as ws:
                ch = await foxws.channels(ws, ["/robot_description"])
                await foxws.subscribe(ws, [(1, ch["/robot_description"]["id"])])
                await asyncio.sleep(1.0)             # the bridge's subscription exists, made with no publisher known
                pub = node.create_publisher(String, "robot_description", latched)
                pub.publish(String(data="<robot name='late'/>"))
                (_t, raw), = await foxws.messages(ws, 1, 1)
                # the bridge's subscription, made best-effort volatile with no publisher known, is now latched
                assert sqtest.wait_for(lambda: (q := bridge_sub()) is not None
                                       and q.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                       and q.reliability == ReliabilityPolicy.RELIABLE, timeout=10)
                return deserialize_message(raw, String).data
        try:
            assert asyncio.run(asyncio.wait_for(session(), 60)) == "<robot name='late'/>"
        except AssertionError as exc:
            raise AssertionError(f"{exc}\nbridge log:\n{procs.output(bridge)}") from None

    finally:
        node.destroy_node()
        assert procs.stop(bridge) == 0, procs.output(bridge)
