"""``recorder``: record topics of the soft_quad graph into a rosbag2 MCAP bag.

``ros2 run soft_quad_analysis recorder [--ros-args -p output:=run1 ...]``

Like ``ros2 bag record``: writes ``./rosbag2_YYYY_MM_DD-HH_MM_SS`` (or the
``output`` parameter), rosbag2 format version 9 (Jazzy), MCAP storage, the
complete message definitions (read from the installed ``share/<pkg>/msg``
files) and RIHS01 type hashes embedded. It subscribes to *serialized*
messages (``raw=True``) and writes the CDR bytes unchanged, with the receive
time of the node clock as log time (so ``use_sim_time:=true`` records sim
time, like ``ros2 bag record --use-sim-time``).

Topics: the ``topics`` parameter (relative names are resolved in the node's
namespace; default: the stack's topics, :data:`DEFAULT_TOPICS`), or every
topic with ``all_topics:=true``. The graph is polled every
``discovery_period_s``, so topics that appear later are picked up. QoS is
matched to the publishers as rosbag2 does: reliable only if every publisher
offers reliable, transient-local only if every publisher offers it, history
keep-last ``queue_depth``. So ``robot_description`` (offered transient-local
by the sim, as by robot_state_publisher) is subscribed transient-local and is
in the bag once even though it was published before the recorder subscribed.

Counters: per topic, messages received (callbacks) and written, write errors,
and messages the middleware reports lost; logged every ``status_period_s``
and at the end, and stored in the bag's ``custom_data``
(``soft_quad.recorder.received`` / ``.written`` / ``.lost`` as JSON).

Shutdown: SIGINT and SIGTERM close the bag completely (MCAP summary and
footer, ``metadata.yaml``). Crash loss is bounded by ``flush_interval_s`` and
``chunk_size_bytes`` (see :mod:`soft_quad_analysis.bagio`); ``soft_quad_analysis
recover BAG`` repairs a killed recording. Flush, discovery and status timers
run on the steady clock: they must keep working when ``use_sim_time`` is set
and ``/clock`` stops.
"""
from __future__ import annotations

import importlib
import json
import sys
from pathlib import Path

from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from soft_quad_core.rosnode import declare, drain_subscriptions, run_node

from . import bagio, msgdefs

#: the stack's own topics plus odometry, /clock, cmd_vel, gait_command, and the robot model for
#: RViz/Foxglove: the TF trees and the URDF (transient-local, so a bag gets it however late the
#: recorder subscribes)
DEFAULT_TOPICS = [
    'limb_curves', 'pma_pressures', 'regulator_voltages', 'supply/pressure', 'supply/flow',
    'diagnostics', 'energy', 'odom', 'joint_states', 'foot_contacts', '/clock', 'cmd_vel',
    'gait_command', '/tf', '/tf_static', 'robot_description',
]


def _import_msg(msgtype: str):
    pkg, kind, name = msgdefs.normalize_type(msgtype).split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


def _rosbags_qos(q, depth_override=None):
    """rclpy QoSProfile -> rosbags Qos (for offered_qos_profiles)."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    def dur(d):
        ns = d.nanoseconds if hasattr(d, 'nanoseconds') else int(d)
        if ns < 0 or ns >= 9223372036854775807:
            return bagio.INFINITE_DURATION
        return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)

    def enum(cls, v, default):
        try:
            return cls(int(v))
        except (ValueError, TypeError):
            return default
    return Qos(enum(QosHistory, q.history, QosHistory.UNKNOWN),
               int(depth_override if depth_override is not None else q.depth),
               enum(QosReliability, q.reliability, QosReliability.UNKNOWN),
               enum(QosDurability, q.durability, QosDurability.UNKNOWN),
               dur(q.deadline), dur(q.lifespan),
               enum(QosLiveliness, q.liveliness, QosLiveliness.UNKNOWN),
               dur(q.liveliness_lease_duration), bool(q.avoid_ros_namespace_conventions))


def adapt_qos(offered: list, depth: int) -> QoSProfile:
    """Subscription QoS compatible with every offered profile (rosbag2's adaptation rule)."""
    reliable = bool(offered) and all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
    latched = bool(offered) and all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def _parse_metadata(items) -> dict[str, str]:
    out = {}
    for it in items:
        if not it:
            continue
        if '=' not in it:
            raise ValueError(f'metadata entry {it!r} is not KEY=VALUE')
        k, v = it.split('=', 1)
        k = k.strip()
        if not k:
            raise ValueError(f'metadata entry {it!r} has an empty key')
        out[k if k.startswith('soft_quad.') else f'soft_quad.{k}'] = v.strip()
    return out


class Recorder(Node):
    def __init__(self, **kw):
        super().__init__('recorder', **kw)
        def d(name, default, desc, lo=None, hi=None):
            declare(self, name, default, desc, lo, hi, read_only=True)
        d('output', '', 'bag directory to create; empty = ./rosbag2_YYYY_MM_DD-HH_MM_SS')
        d('topics', DEFAULT_TOPICS, 'topics to record (relative names resolve in the node namespace)')
        d('all_topics', False, 'record every topic of the graph (except parameter_events, rosout)')
        d('chunk_size_bytes', bagio.DEFAULT_CHUNK_SIZE_BYTES,
          'close the MCAP chunk when it exceeds this many bytes (crash-loss bound)', 1024, 64 * 1024 * 1024)
        d('flush_interval_s', bagio.DEFAULT_FLUSH_INTERVAL_S,
          'close the pending chunk and flush the file at least this often [s] (crash-loss bound)', 0.01, 60.0)
        d('fsync', True, 'fsync after each flush (bounds loss on power failure too)')
        d('discovery_period_s', 0.5, 'how often the graph is polled for new topics [s]', 0.01, 60.0)
        d('queue_depth', 1000, 'subscription history depth (keep-last)', 1, 100000)
        d('status_period_s', 5.0, 'how often counters are logged [s]', 0.1, 3600.0)
        d('metadata', [''], 'KEY=VALUE entries stored in the bag custom_data (prefix soft_quad.)')
        self.add_on_set_parameters_callback(self._on_set)

        p = self.get_parameter
        topics = list(p('topics').value)
        self.all_topics = bool(p('all_topics').value)
        if not topics and not self.all_topics:
            raise ValueError('nothing to record: topics is empty and all_topics is false')
        self.wanted = []
        for t in topics:
            t = str(t).strip()
            if not t:
                continue
            try:
                self.wanted.append(self.resolve_topic_name(t))
            except Exception as exc:  # noqa: BLE001
                raise ValueError(f'invalid topic name {t!r}: {exc}') from None
        meta = _parse_metadata(p('metadata').value)
        out = str(p('output').value).strip() or bagio.default_bag_name()
        self.bag_path = Path(out).expanduser().absolute()
        if self.bag_path.exists():
            raise FileExistsError(f'output {self.bag_path} exists already; not overwriting')
        self.queue_depth = int(p('queue_depth').value)
        self.writer = bagio.BagWriter(self.bag_path, chunk_size_bytes=int(p('chunk_size_bytes').value),
                                      fsync=bool(p('fsync').value), custom_data=meta)
        self.subs: dict[str, object] = {}
        self.skipped: dict[str, str] = {}
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(float(p('discovery_period_s').value), self.discover, clock=steady)
        self.create_timer(float(p('flush_interval_s').value), self.flush, clock=steady)
        self.create_timer(float(p('status_period_s').value), self.log_status, clock=steady)
        self.get_logger().info(
            f'recording into {self.bag_path} (MCAP, rosbag2 v9): '
            + ('all topics' if self.all_topics else ', '.join(self.wanted)))
        self.discover()

    def _on_set(self, params):
        return SetParametersResult(successful=False, reason='recorder parameters are read-only')

    # -- discovery -------------------------------------------------------------
    def discover(self):
        try:
            graph = self.get_topic_names_and_types()
        except Exception as exc:  # noqa: BLE001 - context going down
            self.get_logger().debug(f'graph query failed: {exc}')
            return
        for name, types in graph:
            if name in self.subs or name in self.skipped:
                continue
            if self.all_topics:
                if name.endswith('/parameter_events') or name.endswith('/rosout'):
                    continue
            elif name not in self.wanted:
                continue
            if len(types) != 1:
                self._skip(name, f'more than one type on the topic: {types}')
                continue
            pubs = self.get_publishers_info_by_topic(name)
            if not pubs:
                continue  # only subscribers so far; wait for a publisher to learn its QoS
            self._subscribe(name, types[0], pubs)

    def _skip(self, name, why):
        self.skipped[name] = why
        self.get_logger().error(f'not recording {name}: {why}')

    def _subscribe(self, name, msgtype, pubs):
        try:
            cls = _import_msg(msgtype)
            h = str(getattr(pubs[0], 'topic_type_hash', '') or '')
            conn = self.writer.add_topic(name, msgtype, [_rosbags_qos(pi.qos_profile) for pi in pubs],
                                         type_hash=h if h.startswith('RIHS01_') else None)
        except Exception as exc:  # noqa: BLE001 - unknown type / definition: skip the topic only
            self._skip(name, f'{type(exc).__name__}: {exc}')
            return
        qos = adapt_qos([pi.qos_profile for pi in pubs], self.queue_depth)
        stats = self.writer.stats[name]
        clock = self.get_clock()
        write = self.writer.write
        logger = self.get_logger()

        def cb(data, _conn=conn, _st=stats):
            _st.received += 1
            try:
                write(_conn, clock.now().nanoseconds, data)
            except Exception as exc:  # noqa: BLE001 - count, report once per topic, keep going
                if _st.write_errors == 1:
                    logger.error(f'write failed on {name}: {exc}')

        def lost(ev, _st=stats):
            _st.lost += int(getattr(ev, 'total_count_change', 0) or 0)

        from rclpy.event_handler import SubscriptionEventCallbacks
        try:
            sub = self.create_subscription(cls, name, cb, qos, raw=True,
                                           event_callbacks=SubscriptionEventCallbacks(message_lost=lost))
        except Exception:  # noqa: BLE001 - middleware without message_lost events
            sub = self.create_subscription(cls, name, cb, qos, raw=True)
        self.subs[name] = sub
        self.get_logger().info(
            f'recording {name} [{msgtype}] ({qos.reliability.name.lower()}, '
            f'{qos.durability.name.lower()}, depth {qos.depth})')

    # -- housekeeping ----------------------------------------------------------
    def flush(self):
        try:
            self.writer.flush()
        except Exception as exc:  # noqa: BLE001
            self.get_logger().error(f'flush failed: {exc}')

    def counters(self):
        s = self.writer.stats
        return ({t: v.received for t, v in s.items()}, {t: v.written for t, v in s.items()},
                {t: v.lost for t, v in s.items()}, {t: v.write_errors for t, v in s.items()})

    def log_status(self):
        rec, wr, lost, err = self.counters()
        self.get_logger().info(f'received {sum(rec.values())}, written {sum(wr.values())}, '
                               f'lost {sum(lost.values())}, write errors {sum(err.values())} '
                               f'on {len(rec)} topics')

    def on_shutdown(self):
        """run_node's hook: write what is still queued (a recorder behind a fast graph), close the bag."""
        n = drain_subscriptions(self, self.subs.values())
        if n:
            print(f'[recorder] {n} messages still queued at the stop: written', flush=True)
        self.close()

    def close(self):
        if self.writer.closed:
            return
        rec, wr, lost, err = self.counters()
        for k, v in (('received', rec), ('written', wr), ('lost', lost), ('write_errors', err)):
            self.writer.set_custom_data(f'soft_quad.recorder.{k}', json.dumps(v, sort_keys=True))
        if self.skipped:
            self.writer.set_custom_data('soft_quad.recorder.skipped', json.dumps(self.skipped))
        self.writer.close()
        # plain print as well as the logger: the logger may be gone after shutdown
        print(f'[recorder] closed {self.bag_path}: received {sum(rec.values())}, written '
              f'{sum(wr.values())}, lost {sum(lost.values())}; per topic received '
              f'{json.dumps(rec, sort_keys=True)}', flush=True)


def main(args=None) -> int:
    return run_node(Recorder, 'recorder', args)


if __name__ == '__main__':
    sys.exit(main())
