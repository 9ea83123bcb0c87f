"""Core (ROS-free) tests of soft_quad_sim: model kinematics, statics, stability, trial API.

Every test of a property that does not depend on the engine runs for both
engines (``engine`` fixture: pybullet, mujoco): the two must agree on them.
Tests of one engine's own numerics (its solver, its inertia sensitivity) say so.
"""
import dataclasses
import math

import numpy as np
import pytest

from soft_quad_sim import model as M
from soft_quad_sim.config import SimConfig
from soft_quad_sim.engine import make_engine, validate_curves
from soft_quad_sim.terrain import Terrain
from soft_quad_sim.trial import SettleCache, TrialResult, run_trial

ENGINES = ["pybullet", "mujoco"]


@pytest.fixture(params=ENGINES)
def engine(request):
    return request.param


# Documented heel tolerance of the 8-disc discretisation against eq. (5):
HEEL_TOL_M = 0.003      # phi <= pi/2 (the gait range)
HEEL_TOL_FULL_M = 0.008  # phi <= pi


def test_heel_discretisation_error_bounded():
    worst, worst_full = 0.0, 0.0
    for ph in np.linspace(0, math.pi, 25):
        for th in np.linspace(-math.pi, math.pi, 37):
            e = M.heel_position_error(th, ph)
            worst_full = max(worst_full, e)
            if ph <= math.pi / 2 + 1e-9:
                worst = max(worst, e)
    assert worst <= HEEL_TOL_M
    assert worst_full <= HEEL_TOL_FULL_M


def test_frames_eq10_geometry():
    f = M.module_base_frames(SimConfig())
    # FR points -y, FL +y, BL +y, BR -y; all X_j down; B along -x
    assert np.allclose(f[M.FR, :3, 2], [0, -1, 0]) and np.allclose(f[M.FL, :3, 2], [0, 1, 0])
    assert np.allclose(f[M.BL, :3, 2], [0, 1, 0]) and np.allclose(f[M.BR, :3, 2], [0, -1, 0])
    assert np.allclose(f[M.B, :3, 2], [-1, 0, 0])
    for j in range(5):
        assert np.allclose(f[j, :3, 0], [0, 0, -1])
    assert np.allclose(f[M.FR, :3, 1], [1, 0, 0]) and np.allclose(f[M.FL, :3, 1], [-1, 0, 0])
    assert f[M.BL, 0, 3] == pytest.approx(-0.28) and f[M.BL, 1, 3] == pytest.approx(0.03)


def test_frames_match_gait_library_orientation():
    kin = pytest.importorskip("soft_quad_gait.kinematics")
    ours = M.module_base_frames(SimConfig(), 0.3, 0.5)
    theirs = kin.module_base_transforms(0.3, 0.5)
    for j in range(5):
        assert np.allclose(ours[j, :3, :3], theirs[j, :3, :3], atol=1e-9)


def _floating_sim(**kw):
    cfg = SimConfig(gravity_mps2=0.0, **kw)
    sim = make_engine(cfg)
    return sim


@pytest.mark.parametrize("mode", ["position", "spring"])
@pytest.mark.parametrize("theta,phi", [(0.0, 0.9), (0.6, 1.2), (-2.0, 0.5), (math.pi / 2, 1.5)])
def test_statics_no_load_reaches_eq5(theta, phi, mode, engine):
    sim = _floating_sim(control_mode=mode, engine=engine)
    try:
        th = np.full(5, theta)
        ph = np.full(5, phi)
        th[4], ph[4] = 0.0, 0.0
        sim.reset(th, ph, base_height_m=0.5)
        # start straight, then command: the springs must carry the limbs to the pose
        sim.reset(np.zeros(5), np.zeros(5), base_height_m=0.5)
        sim.set_curves(th, ph)
        sim.step(int(3.0 / sim.time_step_s))
        heels = sim.heel_positions_local()
        for j in M.LIMBS:
            target = M.cc_point(theta, phi, 0.24)
            assert np.linalg.norm(heels[j] - target) <= HEEL_TOL_M + 0.001, (j, heels[j], target)
    finally:
        sim.close()


def _tip_moment_bend(moment, phi_cmd=0.0, seconds=4.0, **kw):
    """Bend phi (eq. 6 from the heel) of FR after ``seconds`` under a tip moment about Y_j (balanced on the base)."""
    sim = _floating_sim(**kw)
    try:
        ph0 = np.array([phi_cmd] * 4 + [0.0])
        sim.reset(np.zeros(5), ph0, base_height_m=0.5)
        j = M.FR
        n = sim.config.discs_per_module
        for _ in range(int(seconds / sim.time_step_s)):
            # with an equal and opposite moment on the base: no net external moment
            sim.apply_tip_moment(j, [0.0, moment, 0.0], react_on_base=True)
            sim.step(1)
        heel = sim.heel_positions_local()[j]
        # bend angle of a constant-curvature module = angle between base and tip Z axes (eq. 4)
        q = sim.joint_states()[1][j * n:(j + 1) * n]
        _, R = M.module_chain_fk(q, sim.config.module_length_m)
        phi = math.acos(max(-1.0, min(1.0, R[2, 2])))
        return phi, heel
    finally:
        sim.close()


@pytest.mark.parametrize("moment", [0.2, 0.6, -0.4])
def test_pure_moment_gives_phi_M_over_Kb(moment, engine):
    """Spring mode: a tip moment M about Y_j (bending towards +X_j) gives phi = M / K_b (eq. 9)."""
    phi, heel = _tip_moment_bend(moment, control_mode="spring", engine=engine)
    expected = abs(moment) / SimConfig().bending_stiffness_nm_per_rad
    assert phi == pytest.approx(expected, rel=0.03)
    assert math.copysign(1, heel[0]) == math.copysign(1, moment)   # bends towards +X_j for M > 0


def test_position_mode_holds_pose_below_eq9_cap_and_yields_above(engine):
    """Position mode (default): the motors keep the commanded bend under moments below
    the per-joint cap K_b * phi_max (eq. 9, 3.71 N*m) and give way above it."""
    cap = SimConfig().motor_torque_limit_nm
    assert cap == pytest.approx(1.18 * math.pi)
    phi_hold, _ = _tip_moment_bend(0.6, phi_cmd=0.9, engine=engine)         # spring mode: 0.51 rad more
    assert phi_hold == pytest.approx(0.9, abs=0.03)
    phi_near, _ = _tip_moment_bend(0.8 * cap, phi_cmd=0.9, engine=engine)   # still holds close to the cap
    assert phi_near == pytest.approx(0.9, abs=0.08)
    # above it the motors give way: the limb folds and, as long as the moment is held, keeps
    # turning (at PyBullet's joint speed limit), so the bend is read early, after 0.25 s
    # (measured: 2.96 rad PyBullet, 2.73 MuJoCo; later readings are a phase of the whirl)
    phi_yield, _ = _tip_moment_bend(1.3 * cap, phi_cmd=0.9, seconds=0.25, engine=engine)
    assert phi_yield > 0.9 + 0.5


def test_mujoco_servo_rows_track_a_small_step_without_extra_dofs():
    """MuJoCo's own numerics: the position servos are friction-loss rows on the 40 joints themselves
    (no degrees of freedom beyond the robot's 6 + 40) whose reference the engine shifts to the
    motor's velocity v* each step; in free fall, a small step command (far below the cap) is
    tracked to within 1 % in 5 steps and 0.01 % in 24 (measured 0.8 % and 0.0002 %)."""
    sim = make_engine(SimConfig(engine="mujoco", gravity_mps2=0.0))
    try:
        assert sim._m.nv == 6 + 40 and sim._m.nu == 0 and sim._m.ntendon == 0
        theta, phi = sim.commanded_curves
        sim.reset(theta, phi, base_height_m=0.5)
        q0 = sim.joint_states()[1]
        sim.set_curves(theta, phi + 0.002)
        u = sim.commanded_joint_targets
        step = np.abs(u - q0).max()
        sim.step(5)
        assert np.abs(sim.joint_states()[1] - u).max() < 0.01 * step
        sim.step(19)
        assert np.abs(sim.joint_states()[1] - u).max() < 1e-4 * step
    finally:
        sim.close()


@pytest.mark.parametrize("mode", ["position", "spring"])
def test_stands_and_settles(mode, engine):
    sim = make_engine(SimConfig(control_mode=mode, engine=engine))
    try:
        sim.step(int(2.0 / sim.time_step_s))
        lin, ang = sim.base_velocity()
        assert np.linalg.norm(lin) < 0.01 and np.linalg.norm(ang) < 0.05
        contact, force = sim.foot_contacts()
        assert contact.all()
        mg = sim.config.robot_mass_kg * sim.config.gravity_mps2
        assert force.sum() == pytest.approx(mg, rel=0.05)
        pos, _ = sim.base_pose()
        assert pos[2] > 0.08
        assert not sim.body_contact()
    finally:
        sim.close()


def test_set_curves_rejects_bad_input_and_keeps_command(engine):
    sim = make_engine(SimConfig(engine=engine))
    try:
        good = sim.commanded_joint_targets
        for th, ph in [([np.nan] * 5, [0.5] * 5), ([0] * 5, [np.inf] * 5), ([0] * 4, [0.5] * 4),
                       ([0] * 5, [-0.1] * 5), ([0] * 5, [3.5] * 5), ("abc", [0] * 5)]:
            with pytest.raises(ValueError):
                sim.set_curves(th, ph)
            assert np.array_equal(sim.commanded_joint_targets, good)
        # theta is an angle (LimbCurves contract): 4 rad is the same plane as 4 - 2 pi
        sim.set_curves([4.0] * 5, [0.5] * 5)
        wrapped = sim.commanded_joint_targets
        sim.set_curves([4.0 - 2 * math.pi] * 5, [0.5] * 5)
        np.testing.assert_allclose(sim.commanded_joint_targets, wrapped, atol=1e-12)
    finally:
        sim.close()
    with pytest.raises(ValueError):
        validate_curves([0] * 5, [float("nan")] * 5)


def test_config_yaml_roundtrip(tmp_path):
    import yaml
    cfg = SimConfig(friction=0.7, actuator_lag_s=0.1)
    f = tmp_path / "c.yaml"
    f.write_text(yaml.safe_dump({"sim": cfg.to_dict()}))
    assert SimConfig.from_yaml(f) == cfg
    assert SimConfig.from_dict(cfg.to_dict()) == cfg
    for bad in ({"friction": float("nan")}, {"time_step_s": -1}, {"nope": 1}, {"discs_per_module": 7}):
        with pytest.raises(ValueError):
            SimConfig.from_dict(bad)
    assert SimConfig().mu_effective == pytest.approx(0.648)


@pytest.mark.parametrize("mode", ["position", "spring"])
def test_actuator_lag_shrinks_fast_motion(mode, engine):
    """With a first-order lag the applied bend lags and shrinks a 2 Hz command."""
    amps = []
    for lag in (0.0, 0.25):
        sim = make_engine(SimConfig(gravity_mps2=0.0, actuator_lag_s=lag, control_mode=mode, engine=engine))
        try:
            sim.reset(np.zeros(5), np.zeros(5), base_height_m=0.5)
            qs = []
            for k in range(int(3.0 / sim.time_step_s)):
                t = k * sim.time_step_s
                ph = np.array([0.5 + 0.4 * math.sin(2 * math.pi * 2.0 * t)] * 4 + [0.0])
                sim.set_curves(np.zeros(5), ph)
                sim.step(1)
                if t > 1.5:
                    qs.append(sim.joint_states()[1][3])     # FR, a Y joint
            amps.append(np.ptp(qs))
        finally:
            sim.close()
    assert amps[1] < 0.5 * amps[0]


def test_render_rgb(engine):
    sim = make_engine(SimConfig(engine=engine))
    try:
        img = sim.render_rgb(64, 48)
        assert img.shape == (48, 64, 3) and img.dtype == np.uint8 and img.std() > 0
        with pytest.raises(ValueError):
            sim.render_rgb(0, 48)
    finally:
        sim.close()


# --------------------------------------------------------------------------- trials
gaits = pytest.importorskip("soft_quad_gait.gaits")


def test_best_trot_moves_forward_and_does_not_fall(engine):
    r = run_trial(gaits.PAPER_BEST_TROT, duration_s=10.0, config=SimConfig(engine=engine))
    assert isinstance(r, TrialResult)
    assert r.outcome == "ok", r.message
    assert not r.fell
    assert r.mean_speed_mps > 0.02
    assert r.contact_pattern.shape[1] == 4 and r.contact_pattern.any()
    assert r.path_xy.shape[1] == 2
    d = r.to_dict()
    assert "contact_pattern" not in d and "trajectory" not in d and d["outcome"] == "ok"
    import json
    json.dumps(d)
    # every sample is kept: 10 s at 4 steps (1/60 s) per sample, plus the start and the end
    tr = r.trajectory
    n = len(tr)
    assert n == len(r.path_xy) == int(np.ceil(2400 / 4)) + 1
    assert r.sample_period_s == pytest.approx(1 / 60)
    assert tr.time_s[0] == 0.0 and tr.time_s[-1] == pytest.approx(10.0)
    assert np.all(np.diff(tr.time_s) > 0)
    assert tr.centre_xyz.shape == (n, 3) and tr.heel_xyz.shape == (n, 4, 3) and tr.foot_force_n.shape == (n, 4)
    assert np.array_equal(tr.centre_xyz[:, :2], r.path_xy) and np.array_equal(tr.foot_contact, r.contact_pattern)
    assert tr.yaw_rad.shape == tr.roll_rad.shape == tr.pitch_rad.shape == tr.body_on_ground.shape == (n,)
    assert r.yaw_rate_radps == pytest.approx((tr.yaw_rad[-1] - tr.yaw_rad[0]) / 10.0)
    assert not tr.body_on_ground.any() and np.all(tr.heel_xyz[:, :, 2] > -0.01)
    assert r.engine == engine
    json.dumps(r.to_dict(include_arrays=True))
    # the run measures (soft_quad_core.measures) and the gait class are part of the result
    assert d["peak_speed_60hz_mps"] >= d["peak_speed_mps"] > d["net_speed_mps"] > 0.02
    assert d["gait_class"] in ("trot", "slipping", "crawl", "irregular", "stalled") and d["gait_class_reasons"]
    assert 0.0 <= d["diagonal_fraction"] <= 1.0 and d["diagonal_alternations_per_cycle"] > 1.0


def test_trotting_60s_numerically_stable(engine):
    r = run_trial(gaits.PAPER_BEST_TROT, duration_s=60.0, stop_on_fall=False, config=SimConfig(engine=engine))
    assert r.outcome in ("ok", "fell"), r.message      # never "unstable"
    assert np.all(np.isfinite(r.path_xy))


def test_trial_deterministic(engine):
    p = dataclasses.replace(gaits.PAPER_BEST_TROT, frequency_hz=0.95)
    a = run_trial(p, duration_s=2.0, config=SimConfig(engine=engine)).to_dict(include_arrays=True)
    b = run_trial(p, duration_s=2.0, config=SimConfig(engine=engine)).to_dict(include_arrays=True)
    for k in a:
        if k != "wall_time_s":
            assert a[k] == b[k], k


def test_sample_values_are_sample(engine):
    sim = make_engine(SimConfig(engine=engine))
    try:
        sim.reset()
        sim.step(120)
        s = sim.sample()
        vals, contact, force, body = sim.sample_values()
        assert vals == (s.base_position.tolist() + s.base_orientation.tolist() + s.base_linear_velocity.tolist()
                        + s.back_coupler_position.tolist() + s.heel_positions.ravel().tolist())
        assert contact == s.foot_contact.tolist() and any(contact)
        assert force == s.foot_force.tolist() and body == s.body_contact
    finally:
        sim.close()


def test_mujoco_snapshot_restore_repeats_the_steps_bit_for_bit():
    sim = make_engine(SimConfig(engine="mujoco"))
    try:
        sim.reset()
        sim.step(100)
        snap = sim.snapshot()
        q = M.curves_to_joint_angles(np.full(5, 0.3), np.full(5, 0.6), 8).reshape(1, -1).repeat(50, axis=0)

        def run():
            sim.step_joint_targets(q)
            return sim.sample_values(), sim.joint_states()[1].tolist(), sim.time_s, sim.commanded_joint_targets.tolist()

        first = run()
        sim.step(30)
        sim.restore(snap)
        assert sim.time_s == 100 * sim.time_step_s
        assert run() == first
        other = make_engine(SimConfig(engine="mujoco", friction=0.5))
        with pytest.raises(ValueError):
            other.restore(snap)
        other.close()
    finally:
        sim.close()
    assert make_engine(SimConfig(engine="pybullet")).snapshot() is None


def test_settle_cache_gives_the_same_trials(engine):
    """A SettleCache (what a sweep worker uses) restores settled starts and reuses engines: the trials are
    those without it, bit for bit, for hits (the same stance pose: x_d and rho and D unchanged), misses
    and a reused engine after another config."""
    base = dataclasses.replace(gaits.PAPER_BEST_TROT, frequency_hz=0.95)
    same_stance = dataclasses.replace(base, frequency_hz=0.65, delta_t_s=0.51)
    other_stance = dataclasses.replace(base, x_d_m=0.09)
    cfg, slope = SimConfig(engine=engine), SimConfig(engine=engine, terrain=Terrain(kind="slope", slope_rad=0.1))
    runs = [(base, cfg), (same_stance, cfg), (other_stance, cfg), (base, slope), (base, cfg), (other_stance, cfg)]
    if engine == "pybullet":
        runs = runs[:3]
    cache = SettleCache()
    for p, c in runs:
        want = run_trial(p, duration_s=1.5, config=c).to_dict(include_arrays=True)
        got = run_trial(p, duration_s=1.5, config=c, settle_cache=cache).to_dict(include_arrays=True)
        for k in want:
            if k != "wall_time_s":
                assert got[k] == want[k], k
    if engine == "mujoco":
        assert (cache.hits, cache.misses) == (3, 3)
    cache.clear()


def test_trial_bad_inputs_never_raise():
    r = run_trial(dataclasses.replace(gaits.PAPER_BEST_TROT, stride_radius_m=0.5), duration_s=1.0)
    assert r.outcome in ("ik_failed", "invalid") and r.message
    r = run_trial(dataclasses.replace(gaits.PAPER_BEST_TROT, frequency_hz=float("nan")), duration_s=1.0)
    assert r.outcome == "invalid" and r.message
    r = run_trial(gaits.PAPER_BEST_TROT, duration_s=-1.0)
    assert r.outcome == "invalid"
    r = run_trial("not params", duration_s=1.0)
    assert r.outcome == "invalid"


# The paper's Fig. 11 turn: rho_I = 4 cm and rho_O = 6 cm at lambda = 40 cm, which the gait
# library gives with heel_offset_m = 0.08 (d_O = d_I = 8 cm in eq. 24; see its README).
@pytest.mark.parametrize("lam", [-0.4, 0.4])
def test_turn_direction_rep103(lam):
    """lambda < 0 (right) -> negative yaw rate, lambda > 0 (left) -> positive (REP-103).

    PyBullet, at the best trot's 0.8 Hz. The turn response depends on f in both engines
    (right way at 0.5-0.65 Hz, reversed at 1.0 Hz, measured in the sim README); at 0.8 Hz
    PyBullet is still on the right side and MuJoCo already reversed (+0.043 / -0.039 rad/s),
    so the engine-independent check is test_turn_direction_both_engines at 0.65 Hz.
    """
    params = dataclasses.replace(gaits.PAPER_BEST_TROT, stride_radius_m=0.04, heel_offset_m=0.08,
                                 turn_radius_m=lam)
    g = gaits.Gait(params)
    outer = [M.FL, M.BL] if lam < 0 else [M.FR, M.BR]
    assert g.stride_radii_m[outer] == pytest.approx(0.06, abs=2e-3)
    r = run_trial(params, duration_s=10.0, stop_on_fall=False)
    assert r.outcome == "ok", r.message
    # clearly signed: at least 0.01 rad/s (measured: -0.022 right, +0.030 left; the straight
    # best trot gives +0.007 at the same friction, test_best_trot_goes_straight)
    assert math.copysign(1, r.yaw_rate_radps) == math.copysign(1, lam), r.to_dict()
    assert abs(r.yaw_rate_radps) > 0.01, r.to_dict()
    assert r.angular_speed_per_turn_radius == pytest.approx(abs(r.yaw_rate_radps) / 0.4)


@pytest.mark.parametrize("lam", [-0.4, 0.4])
def test_turn_direction_both_engines(lam, engine):
    """The Fig. 11 turn at 0.65 Hz turns the commanded way in both engines (REP-103).

    Measured (10 s, yaw rate right / left): PyBullet -0.092 / +0.098, MuJoCo -0.072 / +0.071 rad/s.
    """
    params = dataclasses.replace(gaits.PAPER_BEST_TROT, stride_radius_m=0.04, heel_offset_m=0.08,
                                 turn_radius_m=lam, frequency_hz=0.65)
    r = run_trial(params, duration_s=10.0, stop_on_fall=False, config=SimConfig(engine=engine))
    assert r.outcome == "ok", r.message
    assert math.copysign(1, r.yaw_rate_radps) == math.copysign(1, lam), r.to_dict()
    assert abs(r.yaw_rate_radps) > 0.03, r.to_dict()


# PyBullet. The default model raises the discs' and couplers' rotational inertia 50x (a numerical choice,
# config.py). The turn *direction* of the position model must not hang on that knob
# (benchmarks/sim_actuation_alternatives.py --study inertia, and the sim README).
# Measured at 1/240 s: scale 10 -0.037 / +0.043, 25 -0.038 / +0.050, 50 -0.022 / +0.030 rad/s;
# the true inertias (scale 1) at 1/480 s, where they are converged in dt: -0.033 / +0.034.
# Above 50 the sign is lost (100: +0.046 / -0.024, 200: +0.15 / -0.15), which is why the
# default stops at 50, and what this test guards.
@pytest.mark.parametrize("scale,dt", [(10.0, 1 / 240), (25.0, 1 / 240), (1.0, 1 / 480)])
@pytest.mark.parametrize("lam", [-0.4, 0.4])
def test_turn_direction_independent_of_numerical_inertia(lam, scale, dt):
    params = dataclasses.replace(gaits.PAPER_BEST_TROT, stride_radius_m=0.04, heel_offset_m=0.08,
                                 turn_radius_m=lam)
    cfg = SimConfig(disc_inertia_scale=scale, coupler_inertia_scale=scale, time_step_s=dt)
    r = run_trial(params, duration_s=10.0, config=cfg, stop_on_fall=False)
    assert r.outcome == "ok", r.message
    assert math.copysign(1, r.yaw_rate_radps) == math.copysign(1, lam), r.to_dict()
    assert abs(r.yaw_rate_radps) > 0.01, r.to_dict()


@pytest.mark.parametrize("friction", [0.6, 1.0 / 1.08])
def test_best_trot_goes_straight(friction, engine):
    """The paper's best trot on the symmetric model goes nearly straight.

    Bounds: the model is mirror-symmetric (test_sim_symmetry.py), but any start breaks the
    trot's left-right symmetry (one diagonal pair starts first) and nothing restores the
    heading, so a small yaw rate remains; measured with the position motors (default):
    +0.007 rad/s / +3 cm (mu = 0.65) and -0.031 rad/s / -30 cm (mu = 1.0) in 10 s. Bounds
    0.05 rad/s and 0.4 m (a circle of radius v / 0.05 = 1.2 m); the spring actuation fails
    them by far (+-0.22 rad/s, 0.7-1.1 m: it circles).
    """
    r = run_trial(gaits.PAPER_BEST_TROT, duration_s=10.0, config=SimConfig(friction=friction, engine=engine))
    assert r.outcome == "ok", r.message
    assert abs(r.yaw_rate_radps) < 0.05, r.to_dict()
    assert abs(r.lateral_drift_m) < 0.4, r.to_dict()
    assert r.mean_speed_mps > 0.03


def test_control_mode_and_motor_settings_validated():
    assert SimConfig().control_mode == "position"
    for bad in ({"control_mode": "torque"}, {"position_gain": 0.0}, {"position_gain": float("nan")},
                {"velocity_gain": -1.0}, {"position_max_torque_nm": -1.0}):
        with pytest.raises(ValueError):
            SimConfig.from_dict(bad)
    assert SimConfig(position_max_torque_nm=2.0).motor_torque_limit_nm == 2.0


def test_start_blend_removes_the_first_sample_jump():
    from soft_quad_sim.trial import blend_from_pose
    g = gaits.Gait(gaits.PAPER_BEST_TROT)
    dt = SimConfig().time_step_s
    t = np.arange(int(1.0 / dt)) * dt
    th, ph, _, _ = g.sample_array(t)
    th0, ph0 = g.stance_pose()
    # without the blend the first command is far from the held stance pose (heels at the chord ends)
    k0 = ph0 * np.cos(th0), ph0 * np.sin(th0)
    jump = np.hypot(ph[0] * np.cos(th[0]) - k0[0], ph[0] * np.sin(th[0]) - k0[1]).max()
    assert jump > 0.1
    bt, bp = blend_from_pose(th, ph, th0, ph0, t, 0.5)
    assert np.allclose(bp[0], ph0) and np.allclose(np.where(ph0 > 0, bt[0], 0), np.where(ph0 > 0, th0, 0))
    assert np.allclose(bt[t >= 0.5], th[t >= 0.5]) and np.allclose(bp[t >= 0.5], ph[t >= 0.5])
    kx, ky = bp * np.cos(bt), bp * np.sin(bt)
    assert np.hypot(np.diff(kx, axis=0), np.diff(ky, axis=0)).max() < 0.05     # per 4 ms step
    r = run_trial(gaits.PAPER_BEST_TROT, duration_s=1.0, start_blend_s=float("nan"))
    assert r.outcome == "invalid" and "start_blend_s" in r.message
