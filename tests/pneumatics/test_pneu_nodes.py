"""The pneumatics and energy_monitor nodes over real DDS between processes."""
import json
import math
import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import sqtest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pneu_harness import Harness  # noqa: E402

from soft_quad_core.constants import P_ATM_PA
from soft_quad_pneumatics.devices import (
    itv3050_voltage_for_pressure,
    pfm711_voltage_for_flow,
    pse530_voltage_for_pressure,
)

pytestmark = pytest.mark.ros
HERE = Path(__file__).resolve().parent
V_CEIL = float(itv3050_voltage_for_pressure(325e3))
TROT_THETA = [0.3, -0.3, 2.8, -2.8, 0.0]
TROT_PHI = [1.2, 0.9, 2.5, 0.4, 0.0]
DIAG_WARN, DIAG_ERROR, DIAG_OK = b"\x01", b"\x02", b"\x00"


def _lvl(status):
    return status.level if isinstance(status.level, bytes) else bytes([status.level])


def _spawn_pneumatics(procs, *params, exe=None):
    args = [sqtest.ws_exe("soft_quad_pneumatics", "pneumatics")] if exe is None else exe
    args = list(args) + ["--ros-args"]
    for p in params:
        args += ["-p", p]
    return procs.spawn(args, name="pneumatics")


def _all_within_limits(h):
    v = np.array([x[1] for x in h.volts])
    return v.size > 0 and np.all(np.isfinite(v)) and v.min() >= 0.0 and v.max() <= V_CEIL + 1e-9


def test_pneumatics_watchdog_vents_and_resumes(ros_domain, rclpy_context, procs):
    period = 0.01
    timeout = 0.25
    p = _spawn_pneumatics(procs, f"watchdog_timeout_s:={timeout}", f"rate_hz:={1 / period}")
    h = Harness(rclpy_context)
    try:
        assert h.wait_connected(), procs.output(p)
        t_last = h.publish_for(1.0, TROT_THETA, TROT_PHI)
        assert any(max(v) > 0 for _, v, _ in h.volts), "commands never reached the regulators"
        n_before = len(h.volts)
        h.spin(1.0)
        later = h.volts[n_before:]
        zeros = [t for t, v, _ in later if max(v) == 0.0 and min(v) == 0.0]
        assert zeros, "watchdog did not vent"
        delay = zeros[0] - t_last
        # within the timeout plus one loop period (+ 100 ms allowance for DDS and scheduling)
        assert timeout - 0.02 <= delay <= timeout + period + 0.1, delay
        assert any(_lvl(s) == DIAG_WARN and "watchdog" in s.message for _, s in h.diags)
        # resumes
        h.publish_for(0.5, TROT_THETA, TROT_PHI)
        assert max(h.volts[-1][1]) > 0
        assert _lvl(h.diags[-1][1]) == DIAG_OK or any(
            _lvl(s) == DIAG_OK for t, s in h.diags if t > zeros[0])
        # commanded pressures published and consistent with the voltages
        assert h.press and max(h.press[-1][1]) <= 325e3
        assert _all_within_limits(h)
        # the sim supply reports a pressure (absolute) and a non-negative flow
        assert h.supply_p[-1] == pytest.approx(800e3 + P_ATM_PA, rel=0.01)
        assert min(h.supply_q) >= 0 and max(h.supply_q) > 0
    finally:
        h.close()


def test_pneumatics_applies_samples_sent_ahead_at_their_stamps(ros_domain, rclpy_context, procs):
    """A burst of samples stamped up to 0.7 s ahead (gait_generator's horizon_s): each is
    commanded (its RegulatorVoltages published, with its stamp) only once the clock reaches it."""
    from builtin_interfaces.msg import Time as TimeMsg

    from soft_quad_msgs.msg import RegulatorVoltages

    p = _spawn_pneumatics(procs, "watchdog_timeout_s:=1.0")
    h = Harness(rclpy_context)
    arrivals = []
    h.node.create_subscription(RegulatorVoltages, "regulator_voltages",
                               lambda m: arrivals.append((time.time(), m.header.stamp.sec * 10**9
                                                          + m.header.stamp.nanosec, max(m.voltage))), 100)
    try:
        assert h.wait_connected(), procs.output(p)
        h.spin(0.3)
        t0 = time.time_ns() + 500_000_000
        stamps = [t0 + 10_000_000 * k for k in range(20)]
        for ts in stamps:
            m = h.curves(TROT_THETA, TROT_PHI)
            m.header.stamp = TimeMsg(sec=ts // 10**9, nanosec=ts % 10**9)
            h.pub.publish(m)
        h.spin(1.2)
        got = {st: t for t, st, vmax in arrivals if vmax > 0}
        assert sorted(got) == stamps, (len(got), procs.output(p))
        for ts in stamps:
            early = ts * 1e-9 - got[ts]
            assert early <= 0.002, f"sample {ts} commanded {early * 1e3:.1f} ms before its stamp"
            assert -got[ts] + ts * 1e-9 > -0.3, "commanded far too late"
        assert _all_within_limits(h)
    finally:
        h.close()


def test_pneumatics_bad_input_vents(ros_domain, rclpy_context, procs):
    p = _spawn_pneumatics(procs, "watchdog_timeout_s:=5.0")
    h = Harness(rclpy_context)
    try:
        assert h.wait_connected(), procs.output(p)
        for theta, phi in [([math.nan] * 5, TROT_PHI), (TROT_THETA, [math.inf] * 5),
                           (TROT_THETA, [1e308] * 5), (TROT_THETA, [-0.5] * 5),
                           (TROT_THETA, [4.0, 0, 0, 0, 0])]:
            h.publish_for(0.3, TROT_THETA, TROT_PHI)
            assert max(h.volts[-1][1]) > 0
            n = len(h.volts)
            h.pub.publish(h.curves(theta, phi))
            h.spin(0.3)
            assert len(h.volts) > n and max(h.volts[-1][1]) == 0.0, (theta, phi)
            assert any(_lvl(s) == DIAG_ERROR and "rejected" in s.message for _, s in h.diags)
        # theta outside [-pi, pi] is periodic: wrapped, accepted
        h.publish_for(0.3, [7.0, -9.0, 3.5, 0, 0], TROT_PHI)
        assert max(h.volts[-1][1]) > 0
        assert _all_within_limits(h)
        # the ceiling can never be set above the hard maximum at run time
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        cli = h.node.create_client(SetParameters, "/pneumatics/set_parameters")
        assert cli.wait_for_service(timeout_sec=5.0)
        for name, val in [("ceiling_pa", 400e3), ("hard_max_pa", 900e3)]:
            fut = cli.call_async(SetParameters.Request(
                parameters=[Parameter(name, value=val).to_parameter_msg()]))
            end = time.monotonic() + 5
            while not fut.done() and time.monotonic() < end:
                h.spin(0.05)
            assert fut.done() and not fut.result().results[0].successful, name
        h.publish_for(0.3, [math.pi] * 5, [math.pi] * 5)
        assert max(h.volts[-1][1]) == pytest.approx(V_CEIL)
    finally:
        h.close()
    assert procs.stop(p, signal.SIGINT) == 0


def test_pneumatics_fuzzed_limb_curves_over_dds(ros_domain, rclpy_context, procs):
    """Hypothesis-generated LimbCurves into the real node: no voltage ever outside [0, V(ceiling)]."""
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    p = _spawn_pneumatics(procs, "watchdog_timeout_s:=5.0")
    h = Harness(rclpy_context)
    try:
        assert h.wait_connected(), procs.output(p)
        f = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(-10, 10),
                      st.sampled_from([0.0, math.pi, -math.pi, 1e308, -1e308]))
        sent = []

        @settings(max_examples=150, deadline=None, database=None,
                  suppress_health_check=list(HealthCheck))
        @given(st.lists(f, min_size=5, max_size=5), st.lists(f, min_size=5, max_size=5))
        def fire(theta, phi):
            h.pub.publish(h.curves(theta, phi))
            sent.append((theta, phi))
            h.spin(0.004)

        fire()
        # every command is answered by one RegulatorVoltages (the command's or a vent's)
        h.spin_until(lambda: len(h.volts) >= len(sent))
        assert len(h.volts) >= len(sent), (len(h.volts), len(sent))
        assert _all_within_limits(h)
        assert p.poll() is None, "node died on fuzzed input: " + procs.output(p)
    finally:
        h.close()


def test_pneumatics_hard_max_raised_explicitly(ros_domain, rclpy_context, procs):
    """Raising hard_max_pa at launch is the only way to a higher ceiling."""
    p = _spawn_pneumatics(procs, "hard_max_pa:=450000.0", "ceiling_pa:=400000.0",
                          "baseline_pressure_pa:=200000.0", "effective_area_m2:=0.0001",
                          "watchdog_timeout_s:=5.0")
    h = Harness(rclpy_context)
    try:
        assert h.wait_connected(), procs.output(p)
        h.publish_for(0.3, [math.pi] * 5, [math.pi] * 5)
        assert max(h.volts[-1][1]) == pytest.approx(float(itv3050_voltage_for_pressure(400e3)))
    finally:
        h.close()
    q = _spawn_pneumatics(procs, "ceiling_pa:=400000.0")      # above the default hard max
    q.wait(30)
    assert q.returncode == 2 and "hard_max" in procs.output(q), procs.output(q)


def test_pneumatics_sigterm_leaves_zero_volts(ros_domain, rclpy_context, procs):
    p = _spawn_pneumatics(procs, "watchdog_timeout_s:=5.0")
    h = Harness(rclpy_context)
    try:
        assert h.wait_connected(), procs.output(p)
        h.publish_for(0.5, TROT_THETA, TROT_PHI)
        assert max(h.volts[-1][1]) > 0
        p.send_signal(signal.SIGTERM)
        end = time.monotonic() + 10
        while p.poll() is None and time.monotonic() < end:
            h.spin(0.05)
        h.spin(0.3)
        assert p.returncode == 0, procs.output(p)
        assert h.volts[-1][1] == [0.0] * 15
    finally:
        h.close()


def test_pneumatics_nidaqmx_backend_with_fake_daq(ros_domain, rclpy_context, procs, tmp_path):
    log = tmp_path / "daq.jsonl"
    p_supply, q_supply = 600e3, 30.0 / 60000
    env = {"FAKE_DAQ_LOG": str(log),
           "FAKE_DAQ_AI_VOLTS": f"{float(pse530_voltage_for_pressure(p_supply))},"
                                f"{float(pfm711_voltage_for_flow(q_supply))}"}
    args = [sys.executable, HERE / "run_pneumatics_fake_daq.py", "--ros-args", "-p", "backend:=nidaqmx",
            "-p", "ao_channels:=Dev1/ao0:14", "-p", "ai_pressure_channel:=Dev2/ai3",
            "-p", "ai_flow_channel:=Dev2/ai4", "-p", "ai_sample_rate_hz:=500.0",
            "-p", "watchdog_timeout_s:=5.0"]
    p = procs.spawn(args, name="pneumatics_fake_daq", env=env)
    h = Harness(rclpy_context)
    try:
        assert h.wait_connected(), procs.output(p)
        h.publish_for(0.5, TROT_THETA, TROT_PHI)
        sent = h.volts[-1][1]
        assert max(sent) > 0
        assert h.supply_p[-1] == pytest.approx(p_supply + P_ATM_PA, rel=1e-6)
        assert h.supply_q[-1] == pytest.approx(q_supply, rel=1e-6)
        p.send_signal(signal.SIGTERM)
        end = time.monotonic() + 10
        while p.poll() is None and time.monotonic() < end:
            h.spin(0.05)
        assert p.returncode == 0, procs.output(p)
    finally:
        h.close()
    ev = [json.loads(x) for x in log.read_text().splitlines()]
    ao = [e for e in ev if e["event"] == "add_ao_voltage_chan"]
    assert len(ao) == 1 and ao[0]["channels"] == [f"Dev1/ao{i}" for i in range(15)]
    assert ao[0]["min_val"] == 0.0 and ao[0]["max_val"] == 10.0
    ai = [e for e in ev if e["event"] == "add_ai_voltage_chan"]
    assert [c for e in ai for c in e["channels"]] == ["Dev2/ai3", "Dev2/ai4"]
    tm = [e for e in ev if e["event"] == "cfg_samp_clk_timing"]
    from nidaqmx.constants import AcquisitionType
    assert tm and tm[0]["rate"] == 500.0 and tm[0]["sample_mode"] == AcquisitionType.CONTINUOUS.value
    writes = [e["data"] for e in ev if e["event"] == "write"]
    assert writes[0] == [0.0] * 15                         # starts vented
    assert any(np.allclose(w, sent) for w in writes)       # what was published is what was written
    assert all(min(w) >= 0 and max(w) <= V_CEIL + 1e-9 for w in writes)
    assert writes[-1] == [0.0] * 15                        # vented on SIGTERM
    last_write = max(i for i, e in enumerate(ev) if e["event"] == "write")
    clears = [i for i, e in enumerate(ev) if e["event"] == "clear_task"]
    assert len(clears) == 2 and min(clears) > last_write   # tasks released after venting


def test_pneumatics_nidaqmx_refuses_without_driver(ros_domain, procs):
    """The real nidaqmx package, no NI-DAQmx driver on this machine: clear refusal, exit 2."""
    p = _spawn_pneumatics(procs, "backend:=nidaqmx")
    p.wait(30)
    out = procs.output(p)
    assert p.returncode == 2, out
    assert "FATAL" in out and "cannot start" in out and "NI-DAQmx driver is not installed" in out


def test_pneumatics_fake_daq_wrong_channel_count_refuses(ros_domain, procs, tmp_path):
    args = [sys.executable, HERE / "run_pneumatics_fake_daq.py", "--ros-args", "-p", "backend:=nidaqmx",
            "-p", "ao_channels:=Dev1/ao0:13"]
    p = procs.spawn(args, name="pneumatics_fake_daq", env={"FAKE_DAQ_LOG": str(tmp_path / "d.jsonl")})
    p.wait(30)
    out = procs.output(p)
    assert p.returncode == 2 and "need exactly 15" in out, out


def test_energy_monitor_over_dds(ros_domain, rclpy_context, procs):
    import rclpy
    from builtin_interfaces.msg import Time
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import FluidPressure
    from std_srvs.srv import Trigger

    from soft_quad_msgs.msg import EnergyState, SupplyFlow

    p = procs.spawn([sqtest.ws_exe("soft_quad_pneumatics", "energy_monitor"), "--ros-args",
                     "-p", "publish_rate_hz:=20.0"], name="energy_monitor")
    node = rclpy.create_node("energy_test", context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    got = []
    node.create_subscription(EnergyState, "energy", got.append, 10)
    pp = node.create_publisher(FluidPressure, "supply/pressure", 50)
    pq = node.create_publisher(SupplyFlow, "supply/flow", 50)
    po = node.create_publisher(Odometry, "odom", 50)
    cli = node.create_client(Trigger, "energy_monitor/reset")

    def spin(dt):
        end = time.monotonic() + dt
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.005)

    try:
        assert sqtest.wait_for(lambda: pq.get_subscription_count() and got and cli.service_is_ready(),
                               15, spin=spin), procs.output(p)
        # synthetic stamps: constant P = 500 kPa gauge, Q = 20 L/min for 4 s at 50 Hz, then one
        # out-of-order sample and a 2 s gap; odometry moves 1.0 m in x
        P, Q = 500e3, 20 / 60000
        t0 = 1000.0

        def stamp(t):
            return Time(sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))

        def send(t, x=None):
            m = FluidPressure()
            m.header.stamp = stamp(t)
            m.fluid_pressure = P + P_ATM_PA
            pp.publish(m)
            f = SupplyFlow()
            f.header.stamp = stamp(t)
            f.flow = Q
            pq.publish(f)
            if x is not None:
                o = Odometry()
                o.header.stamp = stamp(t)
                o.pose.pose.position.x = x
                po.publish(o)
            spin(0.004)

        for k in range(201):
            send(t0 + k * 0.02, x=k * 0.005)
        send(t0 + 2.0)            # out of order (older than the last)
        send(t0 + 6.0)            # gap of 2 s: counted, not integrated
        spin(0.5)
        last = got[-1]
        assert last.convention == "gauge"
        assert last.energy == pytest.approx(P * Q * 4.0, rel=1e-6)
        assert last.elapsed == pytest.approx(4.0, rel=1e-6)
        assert last.out_of_order == 1 and last.gaps == 1
        assert last.distance == pytest.approx(1.0, rel=1e-6)
        assert last.cost_of_transport == pytest.approx(P * Q * 4.0 / (0.85 * 9.80665 * 1.0), rel=1e-6)
        fut = cli.call_async(Trigger.Request())
        assert sqtest.wait_for(fut.done, 5, spin=spin) and fut.result().success
        spin(0.3)
        assert got[-1].energy == 0.0 and got[-1].distance == 0.0 and got[-1].gaps == 0
    finally:
        ex.shutdown()
        node.destroy_node()
    assert procs.stop(p, signal.SIGTERM) == 0
    assert "energy_monitor summary (gauge convention" in procs.output(p)


def test_pneumatics_and_energy_monitor_end_to_end(ros_domain, rclpy_context, procs):
    """Trot curves from the gait library -> pneumatics (sim supply) -> energy_monitor."""
    from soft_quad_gait.gaits import PAPER_BEST_TROT, Gait
    from soft_quad_msgs.msg import EnergyState

    p = _spawn_pneumatics(procs, "watchdog_timeout_s:=1.0")
    e = procs.spawn([sqtest.ws_exe("soft_quad_pneumatics", "energy_monitor")], name="energy_monitor")
    h = Harness(rclpy_context)
    got = []
    h.node.create_subscription(EnergyState, "energy", got.append, 10)
    try:
        assert h.wait_connected(), procs.output(p)
        assert sqtest.wait_for(lambda: got, 15, spin=h.spin), procs.output(e)
        gait = Gait(PAPER_BEST_TROT)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 2.5:
            s = gait.sample(time.monotonic() - t0)
            h.pub.publish(h.curves(s.theta, s.phi))
            h.spin(0.01)
        # the monitor publishes on the samples' time: wait (a loaded machine delays delivery) for a
        # message stamped at or after the end of the 2.5 s of commands
        t_stop_ns = h.node.get_clock().now().nanoseconds
        assert sqtest.wait_for(lambda: got[-1].header.stamp.sec * 10**9 + got[-1].header.stamp.nanosec >= t_stop_ns,
                               10, spin=h.spin), got[-1]
        last = got[-1]
        assert last.energy > 0 and last.gaps == 0 and last.out_of_order == 0
        assert last.elapsed > 2.5
        # gauge convention, 800 kPa constant supply: mean power = 800 kPa * mean flow > 0
        assert 0 < last.energy / last.elapsed < 800e3 * 100 / 60000 * 15
        assert _all_within_limits(h)
    finally:
        h.close()
    assert procs.stop(e, signal.SIGINT) == 0
    assert "energy_monitor summary" in procs.output(e)
