"""``foxglove_bridge``: the live ROS 2 graph in Foxglove, over the Foxglove WebSocket protocol.

``ros2 run soft_quad_analysis foxglove_bridge [--ros-args -p port:=8765 -p host:=127.0.0.1]``
(``scripts/run.sh --foxglove`` starts it with the graph), then open
``ws://127.0.0.1:8765`` in Foxglove ("Open connection" -> "Foxglove WebSocket").

Built on the ``foxglove-sdk`` Python package (its WebSocket server speaks the
``foxglove.sdk.v1`` subprotocol). Every topic of the graph (parameter
``topics``, default: all but ``/parameter_events`` and ``/rosout``; the graph is
polled every ``discovery_period_s``) is advertised as a channel with message
encoding ``cdr`` and a ``ros2msg`` schema: the type's complete definition,
the ``.msg`` text with every nested type after a line of ``=`` (what the C++
foxglove_bridge and rosbag2 send, :func:`soft_quad_analysis.msgdefs.full_definition`),
so Foxglove decodes the messages as it does from the C++ bridge. A ROS
subscription (serialised, ``raw=True``: the CDR bytes are forwarded unchanged,
nothing is decoded) exists only while at least one client subscribes to the
channel, so an idle bridge costs the graph nothing but the discovery poll.
Subscriptions match the publishers' QoS as the recorder does (transient-local
where every publisher offers it, so ``robot_description`` reaches a client
that subscribes late). The match is re-checked at every discovery poll: a
subscription made before its publishers were known (or while a stopped
process's publisher was still in the graph) is made again once the offered
QoS calls for another one, so a late description still arrives. Messages carry the node clock's time (sim time with
``use_sim_time``); with ``use_sim_time`` the server also advertises the
``time`` capability and sends the ``/clock`` time to the clients (at most every
``TIME_PERIOD_S`` of sim time), so Foxglove's timeline follows the sim, as with
the C++ bridge.

Listens on ``host`` (default 127.0.0.1, this machine only; ``0.0.0.0`` for
every interface) and ``port`` (default 8765; 0 = a free port, logged). Bad
client messages are answered with a status message by the server and do not
stop it; a client that disconnects abruptly is dropped. On a full ROS 2
install the C++ ``ros-jazzy-foxglove-bridge`` serves the same topics.
"""
from __future__ import annotations

import struct
import sys
import threading

from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from soft_quad_core.rosnode import declare, run_node

from . import msgdefs
from .recorder_node import _import_msg, adapt_qos

#: topics not bridged unless named in ``topics``
EXCLUDED = ('/parameter_events', '/rosout')
#: with use_sim_time, the clients get the sim time at most this often [sim s]
TIME_PERIOD_S = 0.01


def ros2msg_schema(msgtype: str) -> tuple[str, bytes]:
    """(schema name ``pkg/msg/Type``, ros2msg schema bytes) of a message type."""
    t = msgdefs.normalize_type(msgtype)
    return t, msgdefs.full_definition(t).encode('utf-8')


class _Listener:
    """foxglove.websocket.ServerListener: which clients subscribe to which topic (server threads)."""

    def __init__(self):
        self.lock = threading.Lock()
        self.clients: dict[str, set] = {}      # topic -> ids of the clients subscribed to it

    def on_subscribe(self, client, channel) -> None:
        with self.lock:
            self.clients.setdefault(channel.topic, set()).add(client.id)

    def on_unsubscribe(self, client, channel) -> None:
        with self.lock:
            self.clients.get(channel.topic, set()).discard(client.id)

    def active(self) -> set:
        with self.lock:
            return {t for t, c in self.clients.items() if c}


class FoxgloveBridge(Node):
    def __init__(self, **kw):
        super().__init__('foxglove_bridge', **kw)
        import foxglove

        def d(name, default, desc, lo=None, hi=None):
            declare(self, name, default, desc, lo, hi, read_only=True)
        d('host', '127.0.0.1', 'interface to listen on (127.0.0.1: this machine only; 0.0.0.0: all)')
        d('port', 8765, 'TCP port of the WebSocket server (0 = any free port)', 0, 65535)
        d('topics', [''], 'topics to bridge (relative names resolve in the node namespace); empty = all')
        d('discovery_period_s', 0.5, 'how often the graph is polled for new topics [s]', 0.01, 60.0)
        d('queue_depth', 100, 'depth of the ROS subscriptions (keep-last)', 1, 100000)
        self.add_on_set_parameters_callback(
            lambda _p: SetParametersResult(successful=False, reason='foxglove_bridge parameters are read-only'))
        p = self.get_parameter
        self.wanted = [self.resolve_topic_name(str(t).strip()) for t in p('topics').value if str(t).strip()]
        self.queue_depth = int(p('queue_depth').value)
        self._foxglove = foxglove
        self.fox_context = foxglove.Context()
        self.channels: dict[str, object] = {}       # topic -> foxglove.Channel
        self.types: dict[str, str] = {}
        self.subs: dict[str, object] = {}
        self.sub_qos: dict[str, tuple] = {}         # topic -> (reliable, transient-local) it was made with
        self.skipped: dict[str, str] = {}
        self.listener = _Listener()
        host = str(p('host').value)
        self.sim_time = bool(p('use_sim_time').value)
        caps = [foxglove.Capability.Time] if self.sim_time else []
        try:
            self.server = foxglove.start_server(name='soft_quad', host=host, port=int(p('port').value),
                                                capabilities=caps, server_listener=self.listener,
                                                context=self.fox_context)
        except Exception as exc:  # noqa: BLE001 - e.g. the port is in use
            raise RuntimeError(f'cannot serve on {host}:{p("port").value}: {exc}') from None
        self.url = f'ws://{host}:{self.server.port}'
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(float(p('discovery_period_s').value), self.discover, clock=steady)
        self.create_timer(0.02, self.reconcile, clock=steady)
        self._last_time_ns = None
        if self.sim_time:
            from rosgraph_msgs.msg import Clock as ClockMsg
            self.create_subscription(ClockMsg, '/clock', self._on_clock,
                                     QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT), raw=True)
        self.get_logger().info(f'Foxglove WebSocket server on {self.url} (open it in Foxglove: '
                               f'Open connection -> Foxglove WebSocket)')
        self.discover()

    # -- graph -> channels -------------------------------------------------------
    def discover(self) -> None:
        try:
            graph = self.get_topic_names_and_types()
        except Exception:  # noqa: BLE001 - context going down
            return
        for name, types in graph:
            if name in self.channels or name in self.skipped:
                continue
            if self.wanted and name not in self.wanted:
                continue
            if not self.wanted and name in EXCLUDED:
                continue
            if len(types) != 1:
                self._skip(name, f'more than one type on the topic: {types}')
                continue
            try:
                _import_msg(types[0])
                schema_name, schema = ros2msg_schema(types[0])
            except Exception as exc:  # noqa: BLE001 - a type without an installed definition
                self._skip(name, f'{type(exc).__name__}: {exc}')
                continue
            f = self._foxglove
            self.channels[name] = f.Channel(name, message_encoding='cdr', context=self.fox_context,
                                            schema=f.Schema(name=schema_name, encoding='ros2msg', data=schema))
            self.types[name] = types[0]
        for topic in list(self.subs):
            if self._offered_qos(topic)[1] != self.sub_qos.get(topic):
                self.destroy_subscription(self.subs.pop(topic))
                self._subscribe(topic)

    def _on_clock(self, data: bytes) -> None:
        """/clock (serialised rosgraph_msgs/Clock: CDR header, int32 sec, uint32 nanosec) -> the clients' time."""
        if len(data) < 12:
            return
        sec, nsec = struct.unpack_from('<iI' if data[1] == 1 else '>iI', data, 4)
        t = sec * 1_000_000_000 + nsec
        last = self._last_time_ns
        if last is None or t - last >= TIME_PERIOD_S * 1e9 or t < last:
            self._last_time_ns = t
            self.server.broadcast_time(t)

    def _skip(self, name: str, why: str) -> None:
        self.skipped[name] = why
        self.get_logger().warning(f'not bridging {name}: {why}')

    def reconcile(self) -> None:
        """A ROS subscription for every channel a client subscribes to, none for the others."""
        active = self.listener.active()
        for topic in active - set(self.subs):
            if topic in self.channels:
                self._subscribe(topic)
        for topic in set(self.subs) - active:
            self.destroy_subscription(self.subs.pop(topic))
            self.sub_qos.pop(topic, None)

    def _offered_qos(self, topic: str):
        """(subscription QoS for the topic's publishers now, its (reliable, transient-local) key)."""
        try:
            pubs = self.get_publishers_info_by_topic(topic)
        except Exception:  # noqa: BLE001 - context going down
            pubs = []
        qos = adapt_qos([pi.qos_profile for pi in pubs], self.queue_depth)
        return qos, (qos.reliability == ReliabilityPolicy.RELIABLE,
                     qos.durability == DurabilityPolicy.TRANSIENT_LOCAL)

    def _subscribe(self, topic: str) -> None:
        qos, self.sub_qos[topic] = self._offered_qos(topic)
        channel = self.channels[topic]
        clock = self.get_clock()

        def cb(data, _ch=channel):
            _ch.log(data, log_time=clock.now().nanoseconds)
        self.subs[topic] = self.create_subscription(_import_msg(self.types[topic]), topic, cb, qos, raw=True)

    def on_shutdown(self) -> None:
        """run_node's hook: stop the server (clients see the connection close)."""
        try:
            self.server.stop()
        except Exception:  # noqa: BLE001
            pass


def main(args=None) -> int:
    return run_node(FoxgloveBridge, 'foxglove_bridge', args)


if __name__ == '__main__':
    sys.exit(main())
