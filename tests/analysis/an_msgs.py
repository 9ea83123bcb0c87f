"""Deterministic test messages of every recorded type, and their checkers.

make(kind, k, t) builds message k of ``kind`` (rclpy types); check(kind, msg)
takes a message decoded by *any* reader (rosbags dataclasses with numpy
arrays, or mcap_ros2 dynamic objects with lists) and returns k after
verifying every value derived from k, raising AssertionError otherwise.
"""
import math

import numpy as np


def _cls(mod, name):
    def f():
        import importlib
        return getattr(importlib.import_module(mod), name)
    return f


KINDS = {
    'limb_curves': (_cls('soft_quad_msgs.msg', 'LimbCurves'), 'limb_curves'),
    'pma_pressures': (_cls('soft_quad_msgs.msg', 'PmaPressures'), 'pma_pressures'),
    'regulator_voltages': (_cls('soft_quad_msgs.msg', 'RegulatorVoltages'), 'regulator_voltages'),
    'supply_pressure': (_cls('sensor_msgs.msg', 'FluidPressure'), 'supply/pressure'),
    'supply_flow': (_cls('soft_quad_msgs.msg', 'SupplyFlow'), 'supply/flow'),
    'diagnostics': (_cls('diagnostic_msgs.msg', 'DiagnosticArray'), 'diagnostics'),
    'energy': (_cls('soft_quad_msgs.msg', 'EnergyState'), 'energy'),
    'odom': (_cls('nav_msgs.msg', 'Odometry'), 'odom'),
    'joint_states': (_cls('sensor_msgs.msg', 'JointState'), 'joint_states'),
    'foot_contacts': (_cls('soft_quad_msgs.msg', 'FootContacts'), 'foot_contacts'),
    'clock': (_cls('rosgraph_msgs.msg', 'Clock'), '/clock'),
    'cmd_vel': (_cls('geometry_msgs.msg', 'Twist'), 'cmd_vel'),
    'gait_command': (_cls('soft_quad_msgs.msg', 'GaitCommand'), 'gait_command'),
}
TOPIC_TO_KIND = {'/' + v[1].lstrip('/'): k for k, v in KINDS.items()}


def _stamp(msg, t, k):
    msg.header.stamp.sec = int(t)
    msg.header.stamp.nanosec = int((t - int(t)) * 1e9)
    msg.header.frame_id = f'f{k}'


def make(kind, k, t):
    m = KINDS[kind][0]()()
    if hasattr(m, 'header'):
        _stamp(m, t, k)
    if kind == 'limb_curves':
        m.theta = [k + 0.1 * j for j in range(5)]
        m.phi = [0.001 * k + j for j in range(5)]
        m.phase = (k % 100) / 100.0
        m.stance = [bool((k + j) % 2) for j in range(4)]
    elif kind == 'pma_pressures':
        m.pressure = [1000.0 * k + i for i in range(15)]
    elif kind == 'regulator_voltages':
        m.voltage = [(k % 10) + 0.01 * i for i in range(15)]
    elif kind == 'supply_pressure':
        m.fluid_pressure = 400000.0 + k
        m.variance = 0.5
    elif kind == 'supply_flow':
        m.flow = 1e-5 * k
        m.variance = 0.0
    elif kind == 'diagnostics':
        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
        s = DiagnosticStatus(level=bytes([k % 3]), name=f'pneumatics/{k}', message='ok',
                             hardware_id='sim', values=[KeyValue(key='k', value=str(k))])
        m.status = [s]
    elif kind == 'energy':
        m.convention = 'gauge'
        m.energy = 2.0 * k
        m.power = 3.0
        m.distance = 0.01 * k
        m.cost_of_transport = 0.5
        m.elapsed = 0.02 * k
        m.mass = 0.85
        m.gaps = k % 7
        m.out_of_order = 0
    elif kind == 'odom':
        m.child_frame_id = 'base_link'
        m.pose.pose.position.x = 0.01 * k
        m.pose.pose.position.y = -0.002 * k
        m.pose.pose.orientation.z = math.sin(0.001 * k)
        m.pose.pose.orientation.w = math.cos(0.001 * k)
        m.pose.covariance = [float(i) for i in range(36)]
        m.twist.twist.linear.x = 0.4
    elif kind == 'joint_states':
        m.name = [f'j{i}' for i in range(3)]
        m.position = [k * 0.1 + i for i in range(3)]
        m.velocity = []
        m.effort = []
    elif kind == 'foot_contacts':
        m.in_contact = [bool((k >> j) & 1) for j in range(4)]
        m.normal_force = [k + 0.25 * j for j in range(4)]
    elif kind == 'clock':
        m.clock.sec = k
        m.clock.nanosec = 1000 * k
    elif kind == 'cmd_vel':
        m.linear.x = float(k)
        m.angular.z = -0.5 * k
    elif kind == 'gait_command':
        m.gait = k % 3
        m.frequency_hz = 0.8 + k
        m.turn_radius_m = -0.4
        m.duty_cycle = 0.2
    return m


def _a(v):
    return np.asarray(list(v) if not isinstance(v, (bytes, np.ndarray)) else v)


def check(kind, m):
    if hasattr(m, 'header') and kind != 'clock':
        k = int(m.header.frame_id[1:])
    if kind == 'limb_curves':
        assert np.allclose(_a(m.theta), [k + 0.1 * j for j in range(5)])
        assert np.allclose(_a(m.phi), [0.001 * k + j for j in range(5)])
        assert m.phase == (k % 100) / 100.0
        assert [bool(x) for x in m.stance] == [bool((k + j) % 2) for j in range(4)]
    elif kind == 'pma_pressures':
        assert np.array_equal(_a(m.pressure), [1000.0 * k + i for i in range(15)])
    elif kind == 'regulator_voltages':
        assert np.array_equal(_a(m.voltage), [(k % 10) + 0.01 * i for i in range(15)])
    elif kind == 'supply_pressure':
        assert m.fluid_pressure == 400000.0 + k and m.variance == 0.5
    elif kind == 'supply_flow':
        assert m.flow == 1e-5 * k
    elif kind == 'diagnostics':
        s = m.status[0]
        lvl = s.level if isinstance(s.level, int) else s.level[0]
        assert lvl == k % 3 and s.name == f'pneumatics/{k}' and s.values[0].value == str(k)
    elif kind == 'energy':
        assert m.convention == 'gauge' and m.energy == 2.0 * k and m.gaps == k % 7 and m.mass == 0.85
    elif kind == 'odom':
        assert m.child_frame_id == 'base_link'
        assert m.pose.pose.position.x == 0.01 * k and m.pose.pose.position.y == -0.002 * k
        assert m.pose.pose.orientation.z == math.sin(0.001 * k)
        assert np.array_equal(_a(m.pose.covariance), [float(i) for i in range(36)])
    elif kind == 'joint_states':
        assert list(m.name) == [f'j{i}' for i in range(3)]
        assert np.array_equal(_a(m.position), [k * 0.1 + i for i in range(3)])
    elif kind == 'foot_contacts':
        assert [bool(x) for x in m.in_contact] == [bool((k >> j) & 1) for j in range(4)]
        assert np.array_equal(_a(m.normal_force), [k + 0.25 * j for j in range(4)])
    elif kind == 'clock':
        k = m.clock.sec
        assert m.clock.nanosec == 1000 * k
    elif kind == 'cmd_vel':
        k = int(m.linear.x)
        assert m.linear.x == float(k) and m.angular.z == -0.5 * k
    elif kind == 'gait_command':
        k = int(round(m.frequency_hz - 0.8))
        assert m.gait == k % 3 and m.frequency_hz == 0.8 + k and m.turn_radius_m == -0.4
    return k


def header_time(m):
    return m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
