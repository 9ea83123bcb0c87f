"""Gaits, eqs. (13)-(25): fundamental trajectory, trot, turn, crawl, stand, workspace, validation."""
import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from soft_quad_core import constants as C
from soft_quad_gait.gaits import (
    PAPER_BEST_TROT,
    RANGES,
    Gait,
    GaitError,
    GaitParams,
    GaitSample,
    body_bend,
    crawl_params,
    fundamental_trajectory,
    ground_spread,
    outer_stride_radius,
    stance_angle,
    stance_fraction_trot,
    validate_params,
)
from soft_quad_gait.kinematics import MAX_REACH_RATIO, limb_point, limb_transform, module_base_transforms

L = C.MODULE_LENGTH_M


def test_paper_best_trot_defaults():
    p = PAPER_BEST_TROT
    assert (p.gait, p.stride_radius_m, p.duty_cycle, p.x_d_m, p.frequency_hz, p.delta_t_s) == \
        ("trot", 0.06, 0.2, 0.10, 0.8, 0.42)
    assert p.turn_radius_m == 0.0 and p.omega_d_rad == pytest.approx(math.pi / 2)
    g = Gait(p)
    assert g.period_s == pytest.approx(1.25)


def test_stance_angle_from_uniform_angular_speed():
    # chord spans 2 varphi in D tau, arc spans 2 pi - 2 varphi in (1 - D) tau: equal speed iff varphi = pi D
    for D in (0.1, 0.2, 0.3, 0.5):
        vphi = stance_angle(D)
        assert vphi == pytest.approx(math.pi * D)
        assert (2 * vphi) / D == pytest.approx((2 * math.pi - 2 * vphi) / (1 - D))
        # eq. (16) at t = tau: the swing angle has covered the arc exactly
        assert 2 * math.pi * (1 - D) == pytest.approx(2 * math.pi - 2 * vphi)
    assert ground_spread(0.06, 0.2) == pytest.approx(2 * 0.06 * math.sin(math.pi * 0.2))    # eq. (17)


def test_fundamental_trajectory_is_eqs_13_to_16():
    rho, xd, D, tau = 0.06, 0.10, 0.2, 1.25
    ts = D * tau
    vphi = math.pi * D
    t = np.arange(100) * tau / 100                    # the paper's 100 points per period
    x, y, stance = fundamental_trajectory(t / tau, rho, xd, D)
    for ti, xi, yi, si in zip(t, x, y, stance):
        if ti < ts:
            assert si
            assert xi == pytest.approx(xd + rho * math.cos(vphi))
            assert yi == pytest.approx((1 - 2 * ti / ts) * rho * math.sin(vphi))
        else:
            vt = 2 * math.pi * (ti / tau - D)         # eq. (16)
            assert not si
            assert xi == pytest.approx(xd + rho * math.cos(vphi + vt))
            assert yi == pytest.approx(-rho * math.sin(vphi + vt))


@given(st.floats(0.04, 0.10), st.floats(0.1, 0.5), st.floats(0.1, 0.95))
def test_trajectory_closed_and_continuous(rho, D, beta):
    beta = max(beta, D)
    u = np.linspace(0, 1, 20001)
    x, y, _ = fundamental_trajectory(u, rho, 0.1, D, beta)
    step = np.hypot(np.diff(x), np.diff(y)).max()
    assert step < 2 * math.pi * rho * 5e-4 / min(beta, 1 - beta) + 1e-12
    x0, y0, _ = fundamental_trajectory(0.0, rho, 0.1, D, beta)
    x1, y1, _ = fundamental_trajectory(1 - 1e-12, rho, 0.1, D, beta)
    assert float(x0) == pytest.approx(float(x1), abs=1e-9)
    assert float(y0) == pytest.approx(float(y1), abs=1e-9)
    # the chord is the lowest part (largest x, +X_j points down)
    xs, _, s = fundamental_trajectory(u, rho, 0.1, D, beta)
    assert xs[s].min() == pytest.approx(xs.max())


def _robot_heels(g, t):
    """Heel positions of the four limbs in {O_R} (body as the gait commands it)."""
    th, ph, stance, _ = g.sample_array(t)
    out = np.empty((len(t), 4, 3))
    for n in range(len(t)):
        base = module_base_transforms(th[n, 4], ph[n, 4])
        for j in C.LIMBS:
            out[n, j] = (base[j] @ np.append(limb_point(th[n, j], ph[n, j]), 1.0))[:3]
    return out, stance


@pytest.mark.parametrize("params", [
    PAPER_BEST_TROT,
    GaitParams(gait="crawl", frequency_hz=0.5, omega_d_rad=math.pi / 2),
    GaitParams(gait="crawl", omega_d_rad=0.0),
    GaitParams(turn_radius_m=1.5),
    GaitParams(turn_radius_m=-1.5),
    GaitParams(stride_radius_m=0.08, x_d_m=0.08, duty_cycle=0.3),
])
@pytest.mark.parametrize("direction", [1, -1])
def test_every_stance_moves_heel_backward_in_robot_frame(params, direction):
    g = Gait(GaitParams(**{**params.to_dict(), "direction": direction}))
    t = np.linspace(0, g.period_s, 400, endpoint=False)
    heels, stance = _robot_heels(g, t)
    for j in C.LIMBS:
        idx = np.flatnonzero(stance[:, j])
        runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
        assert runs and len(runs[0]) > 3
        for run in runs:
            dx = np.diff(heels[run, j, 0])
            if direction > 0:
                assert np.all(dx < 0), (C.MODULE_NAMES[j], dx)
            else:
                assert np.all(dx > 0), (C.MODULE_NAMES[j], dx)
            # flat chord: the heel stays at one height during stance (straight body)
            if params.turn_radius_m == 0:
                assert np.ptp(heels[run, j, 2]) < 1e-9


def test_heel_lands_on_trajectory_targets():
    g = Gait(PAPER_BEST_TROT)
    t = np.linspace(0, 2.5, 333)
    th, ph, _, _ = g.sample_array(t)
    x, y = g.heel_targets(t)
    p = limb_point(th[:, :4], ph[:, :4])
    np.testing.assert_allclose(p[..., 0], x, atol=1e-9)
    np.testing.assert_allclose(p[..., 1], y, atol=1e-9)
    # left limbs mirror the right ones (theta -> -theta) at equal phase
    g0 = Gait(GaitParams(delta_t_s=0.42))
    a = g0.sample_array(np.array([0.1]))[0][0]
    b = g0.sample_array(np.array([0.1 + g0.period_s / 2]))[0][0]
    assert a[C.FL] == pytest.approx(-b[C.FR])


def test_trot_pairs_and_stance_extension():
    g = Gait(PAPER_BEST_TROT)
    k = stance_fraction_trot(0.2, 0.42, 0.8)
    assert k == pytest.approx(0.2 + 0.42 * 0.8)            # eq. (20): delta_t = tau (k - D)
    assert 1.25 * (k - 0.2) == pytest.approx(0.42)
    assert g.stance_fraction == pytest.approx(k)
    t = np.linspace(0, 10 * g.period_s, 20001)
    _, _, stance, phase = g.sample_array(t)
    # diagonal pairs move together
    np.testing.assert_array_equal(stance[:, C.FR], stance[:, C.BL])
    np.testing.assert_array_equal(stance[:, C.FL], stance[:, C.BR])
    assert stance[:, 0].mean() == pytest.approx(k, abs=1e-3)
    # FL/BR start the cycle in stance (omega = 0), FR/BL half a cycle later (omega_d = pi)
    s = g.sample_array(np.array([0.0, 0.49, 0.5]) * g.period_s)[2]
    assert s[0, C.FL] and s[0, C.BR]
    assert not s[1, C.FR] and s[2, C.FR] and s[2, C.BL]
    np.testing.assert_allclose(g.limb_phase(0.0), [0.5, 0.0, 0.5, 0.0])
    assert np.all((phase >= 0) & (phase < 1))


def _transitions_ok(g):
    """At every stance->swing transition of one pair, is the other pair in stance?"""
    t = np.linspace(0, 5 * g.period_s, 50001)
    _, _, stance, _ = g.sample_array(t)
    ok = True
    for a, b in ((C.FR, C.FL), (C.FL, C.FR)):
        lift = np.flatnonzero(stance[:-1, a] & ~stance[1:, a])
        assert len(lift) >= 4
        ok &= bool(np.all(stance[lift, b] & stance[lift + 1, b]))
    return ok


def test_diagonal_pair_in_stance_at_every_transition_where_paper_says():
    # the paper's best trot (and Fig. 5: tau = 4 s, delta_t = 1.34 s): k > 1/2
    for p in (PAPER_BEST_TROT, GaitParams(frequency_hz=0.25, delta_t_s=1.34)):
        g = Gait(p)
        assert g.stance_fraction > 0.5
        assert g.support_overlap() > 0
        assert _transitions_ok(g)
    # k < 1/2: flight phases, the property fails and support_overlap says so
    g = Gait(GaitParams(frequency_hz=0.25, delta_t_s=0.42))
    assert g.support_overlap() < 0 and not _transitions_ok(g)


def test_trot_delta_t_too_long_rejected():
    with pytest.raises(GaitError, match="no swing"):
        Gait(GaitParams(frequency_hz=1.25, delta_t_s=1.0))


def test_eq24_worked_example_and_eq25():
    # paper: lambda = 40 cm, rho_I = 4 cm -> rho_O = 6 cm, which needs d_O = d_I = 8 cm
    assert outer_stride_radius(0.40, 0.04, 0.08, 0.08) == pytest.approx(0.06)
    thB, phB = body_bend(0.40)
    assert phB == pytest.approx(0.6)
    assert math.degrees(phB) == pytest.approx(34.38, abs=0.01)    # not the paper's 37.2 deg
    assert math.degrees(0.26 / 0.40) == pytest.approx(37.2, abs=0.1)
    g = Gait(GaitParams(turn_radius_m=0.40, stride_radius_m=0.04, heel_offset_m=0.08))
    np.testing.assert_allclose(g.stride_radii_m[[C.FR, C.BR]], 0.06)      # left turn: right = outer
    np.testing.assert_allclose(g.stride_radii_m[[C.FL, C.BL]], 0.04)
    # with d from the kinematics (eq. 5c) the paper's example is out of reach
    with pytest.raises(GaitError, match="too tight"):
        Gait(GaitParams(turn_radius_m=0.40, stride_radius_m=0.04))


def test_turn_strides_and_body_bend_signs():
    left = Gait(GaitParams(turn_radius_m=1.2))
    right = Gait(GaitParams(turn_radius_m=-1.2))
    assert left.stride_radii_m[C.FR] > left.stride_radii_m[C.FL] == pytest.approx(0.06)
    assert right.stride_radii_m[C.FL] > right.stride_radii_m[C.FR] == pytest.approx(0.06)
    assert left.stride_radii_m[C.FR] == pytest.approx(right.stride_radii_m[C.FL])
    # eq. (24) holds with the kinematic d_O, d_I
    assert left.rho_outer_m == pytest.approx(
        outer_stride_radius(1.2, 0.06, left.d_outer_m, left.d_inner_m), rel=1e-9)
    assert left.d_inner_m > left.d_outer_m > 0
    th, ph, _, _ = left.sample_array(np.array([0.0, 0.3]))
    np.testing.assert_allclose(ph[:, C.B], L / 1.2)
    np.testing.assert_allclose(th[:, C.B], -math.pi / 2)
    th, ph, _, _ = right.sample_array(np.array([0.0]))
    assert th[0, C.B] == pytest.approx(math.pi / 2)
    # left turn: the body's back end is bent to +y (the turn centre), so the robot curves left
    base = module_base_transforms(-math.pi / 2, L / 1.2)
    assert base[C.BL][1, 3] > 0
    # straight: body straight
    th, ph, _, _ = Gait(PAPER_BEST_TROT).sample_array(np.array([0.0]))
    assert ph[0, C.B] == 0.0 and th[0, C.B] == 0.0


def test_turn_limits_rejected():
    with pytest.raises(GaitError, match="d_I"):
        Gait(GaitParams(turn_radius_m=0.1))
    with pytest.raises(GaitError, match="too tight"):
        Gait(GaitParams(turn_radius_m=-0.5))


def test_crawl_definition():
    """Eqs. (18)-(19): the limbs of a diagonal pair in phase, FL+BR omega_d / (2 pi) behind FR+BL."""
    g = Gait(GaitParams(gait="crawl", omega_d_rad=math.pi / 2, frequency_hz=0.5))
    assert g.stance_fraction == 0.75
    np.testing.assert_allclose(g.phase_delay, [0.0, 0.25, 0.0, 0.25])
    t = np.linspace(0, 4 * g.period_s, 8001)
    for omega in (0.0, math.pi / 6, math.pi / 2, math.pi):
        g = Gait(GaitParams(gait="crawl", omega_d_rad=omega))
        _, _, s, _ = g.sample_array(np.linspace(0, 4 * g.period_s, 8000, endpoint=False))
        np.testing.assert_array_equal(s[:, C.FR], s[:, C.BL])      # a pair moves together
        np.testing.assert_array_equal(s[:, C.FL], s[:, C.BR])
        # all four in the air for 1/4 - omega_d / 2 pi of the cycle (none from pi/2 on)
        assert g.all_limbs_swing_fraction() == pytest.approx(max(0.0, 0.25 - omega / (2 * math.pi)), abs=1e-3)
        assert np.mean(s.sum(axis=1) == 0) == pytest.approx(g.all_limbs_swing_fraction(), abs=2e-3)
    # omega_d = pi: the trot's pair timing with a crawl's stance: a diagonal pair is always down
    _, _, s, _ = Gait(GaitParams(gait="crawl", omega_d_rad=math.pi)).sample_array(t)
    assert (s[:, C.FR] | s[:, C.FL]).all()
    with pytest.raises(GaitError, match="omega_d_rad"):
        Gait(GaitParams(gait="crawl", omega_d_rad=4.0))


def _shift_matching_mirror(s, n):
    """The time shifts k (samples) with mirror(s)(t) == s(t + k) over the cycle, for a stance schedule s (n, 4)."""
    mirrored = s[:, [C.FL, C.FR, C.BR, C.BL]]           # left <-> right: FR <-> FL, BL <-> BR
    return [k for k in range(n) if np.array_equal(mirrored, np.roll(s, -k, axis=0))]


def test_crawl_footfall_mirror_symmetry():
    """A crawl's footfall pattern is its own left-right mirror image up to a time shift only at omega_d = 0 and
    pi; the mirror image of omega_d is the crawl of 2 pi - omega_d, so at pi/2 (as at every omega_d between)
    the pattern is chiral: FL+BR's swing follows FR+BL's at once, and the reverse waits half a cycle."""
    n = 240
    labels = [0.0, math.pi / 6, math.pi / 4, math.pi / 3, math.pi / 2, 2 * math.pi / 3, 3 * math.pi / 4,
              5 * math.pi / 6, math.pi]
    for omega in labels:
        g = Gait(crawl_params(omega, 0.5))
        _, _, s, _ = g.sample_array(np.arange(n) * g.period_s / n)
        shifts = _shift_matching_mirror(s, n)
        if omega in (0.0, math.pi):
            assert shifts == ([0] if omega == 0.0 else [n // 2])
        else:
            assert shifts == []
            # the mirror image: FR+BL omega_d / (2 pi) of a cycle behind FL+BR (the crawl of 2 pi - omega_d)
            lag = int(round(n * omega / (2 * math.pi)))
            mirrored = s[:, [C.FL, C.FR, C.BR, C.BL]]
            np.testing.assert_array_equal(mirrored[:, [C.FL, C.BR]], s[:, [C.FR, C.BL]])
            np.testing.assert_array_equal(mirrored[:, [C.FR, C.BL]], np.roll(s[:, [C.FR, C.BL]], lag, axis=0))
    # at pi/2: FR+BL swing in u = [3/4, 1), FL+BR in [0, 1/4): back to back, then all four down for half a cycle
    g = Gait(crawl_params(math.pi / 2, 0.5))
    _, _, s, _ = g.sample_array(np.arange(n) * g.period_s / n)
    u = np.arange(n) / n
    np.testing.assert_array_equal(~s[:, C.FR], u >= 0.75)
    np.testing.assert_array_equal(~s[:, C.FL], u < 0.25)
    assert s[(u >= 0.25) & (u < 0.75)].all()


def test_crawl_posture_clears_the_body():
    """The default crawl posture: Table IV's lowest x_d and largest rho; its swing arc rises above the limb origin."""
    p = crawl_params(0.0, 0.5)
    assert (p.gait, p.x_d_m, p.stride_radius_m, p.omega_d_rad, p.frequency_hz) == ("crawl", 0.07, 0.10, 0.0, 0.5)
    assert p.duty_cycle == PAPER_BEST_TROT.duty_cycle
    g = Gait(p)
    assert g.swing_clearance_m == pytest.approx(0.03)
    # the arc's top, in {O_j}: x = x_d - rho < 0 (above the limb origin)
    t = np.linspace(0, g.period_s, 2001)
    x, _ = g.heel_targets(t)
    assert x.min() == pytest.approx(0.07 - 0.10, abs=1e-4)
    assert Gait(GaitParams(gait="crawl")).swing_clearance_m == pytest.approx(-0.04)   # trot strides: below
    assert crawl_params(math.pi, x_d_m=0.09).x_d_m == 0.09


def test_stand_and_stance_pose():
    g = Gait(GaitParams(gait="stand"))
    th, ph = g.stance_pose()
    assert th.shape == ph.shape == (5,)
    xg = 0.10 + 0.06 * math.cos(math.pi * 0.2)            # x_g of Sec. V-C
    for j in C.LIMBS:
        p = limb_point(th[j], ph[j])
        assert p[0] == pytest.approx(xg) and p[1] == pytest.approx(0.0, abs=1e-12)
    assert ph[C.B] == 0.0
    T, P, S, _ = g.sample_array(np.linspace(0, 3, 7))
    np.testing.assert_allclose(T, np.tile(th, (7, 1)))
    np.testing.assert_allclose(P, np.tile(ph, (7, 1)))
    assert S.all()
    # a trot's stance pose is the same heel position
    np.testing.assert_allclose(Gait(PAPER_BEST_TROT).stance_pose()[1], ph)


def test_sample_matches_sample_array():
    g = Gait(PAPER_BEST_TROT)
    s = g.sample(0.37)
    assert isinstance(s, GaitSample)
    th, ph, st_, phase = g.sample_array(np.array([0.37]))
    np.testing.assert_allclose(s.theta, th[0])
    np.testing.assert_allclose(s.phi, ph[0])
    np.testing.assert_array_equal(s.stance, st_[0])
    assert s.phase == pytest.approx(0.37 / 1.25)
    assert s.theta.shape == (5,) and s.stance.shape == (4,) and s.stance.dtype == bool
    t, th, ph, st_, phase = g.cycle(100)
    assert th.shape == (100, 5) and st_.shape == (100, 4) and phase.shape == (100,)
    assert np.all((ph >= 0) & (ph <= math.pi)) and np.all(np.abs(th) <= math.pi)


def test_curve_parameters_continuous_over_cycle():
    for p in (PAPER_BEST_TROT, GaitParams(gait="crawl"), GaitParams(turn_radius_m=1.0)):
        g = Gait(p)
        t = np.linspace(0, 2 * g.period_s, 40001)
        th, ph, _, _ = g.sample_array(t)
        k = np.stack([ph * np.cos(th), ph * np.sin(th)])
        step = np.linalg.norm(np.diff(k, axis=1), axis=0).max()
        assert step <= g.max_bending_rate() * (t[1] - t[0]) * 1.5 + 1e-9
        assert g.max_bending_rate() < 50.0


def test_workspace_table_iv_grid():
    """Table IV: rho > 10 cm or x_d > 11 cm failed IK; here every grid point is either
    a valid gait or a GaitError that names the reach limit, and the decision matches
    the analytic farthest point (the chord ends)."""
    R = MAX_REACH_RATIO * L
    n_ok = n_bad = 0
    for rho, D, xd in itertools.product([0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.10],
                                        [0.1, 0.2, 0.3, 0.4, 0.5], [0.07, 0.08, 0.09, 0.10, 0.11]):
        far = math.sqrt(xd ** 2 + rho ** 2 + 2 * xd * rho * math.cos(math.pi * D))
        p = GaitParams(stride_radius_m=rho, duty_cycle=D, x_d_m=xd, frequency_hz=0.8, delta_t_s=0.42)
        try:
            validate_params(p)
            n_ok += 1
            assert far <= R + 1e-12
        except GaitError as e:
            n_bad += 1
            assert far > R
            assert "reach" in str(e)
    assert n_ok > 0 and n_bad > 0
    for p in (GaitParams(stride_radius_m=0.11), GaitParams(x_d_m=0.12)):
        with pytest.raises(GaitError, match="out of range"):
            validate_params(p)
    with pytest.raises(GaitError, match="reach"):
        validate_params(GaitParams(stride_radius_m=0.10, x_d_m=0.11))


@pytest.mark.parametrize("field,value,msg", [
    ("frequency_hz", float("nan"), "finite"),
    ("frequency_hz", float("inf"), "finite"),
    ("frequency_hz", 2.0, "out of range"),
    ("frequency_hz", 0.0, "out of range"),
    ("stride_radius_m", -0.05, "out of range"),
    ("duty_cycle", 0.9, "out of range"),
    ("x_d_m", float("-inf"), "finite"),
    ("turn_radius_m", float("nan"), "finite"),
    ("gait", "gallop", "unknown gait"),
    ("direction", 0, "direction"),
    ("frequency_hz", "fast", "number"),
    ("heel_offset_m", -1.0, "heel_offset"),
])
def test_bad_params_rejected(field, value, msg):
    p = GaitParams(**{field: value})
    with pytest.raises(GaitError, match=msg):
        Gait(p)
    with pytest.raises(GaitError, match=msg):
        validate_params(p)
    assert issubclass(GaitError, ValueError)


def test_validate_non_params():
    with pytest.raises(GaitError):
        validate_params({"gait": "trot"})


def test_dict_round_trip_and_errors():
    p = GaitParams(gait="crawl", frequency_hz=0.75, omega_d_rad=0.0, turn_radius_m=-2.0)
    assert GaitParams.from_dict(p.to_dict()) == p
    assert GaitParams.from_dict({"frequency_hz": 1}) == GaitParams(frequency_hz=1.0)
    with pytest.raises(GaitError, match="unknown"):
        GaitParams.from_dict({"speed": 1.0})
    with pytest.raises(GaitError, match="number"):
        GaitParams.from_dict({"frequency_hz": "x"})
    with pytest.raises(GaitError, match="mapping"):
        GaitParams.from_dict([1, 2])


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(["trot", "crawl", "stand"]),
       st.floats(*RANGES["frequency_hz"]), st.floats(*RANGES["stride_radius_m"]),
       st.floats(*RANGES["duty_cycle"]), st.floats(*RANGES["x_d_m"]),
       st.floats(*RANGES["delta_t_s"]), st.floats(-5, 5), st.floats(*RANGES["omega_d_rad"]))
def test_any_params_valid_or_clear_error(gait, f, rho, D, xd, dt, lam, om):
    p = GaitParams(gait=gait, frequency_hz=f, stride_radius_m=rho, duty_cycle=D, x_d_m=xd,
                   delta_t_s=dt, turn_radius_m=lam, omega_d_rad=om)
    try:
        g = Gait(p)
    except GaitError as e:
        assert str(e)
        return
    th, ph, s, phase = g.sample_array(np.linspace(0, g.period_s, 50))
    assert np.all(np.isfinite(th)) and np.all(np.isfinite(ph))
    assert np.all((ph >= 0) & (ph <= math.pi))
    # full pose: limb_transform on every module works
    assert np.all(np.isfinite(limb_transform(th, ph)))


def test_table_iv_delta_t_column_against_eq20():
    """Table IV's Delta t column is tau (k - D) with k - D ~ 1/3 (eq. 20), i.e. k ~ D + 1/3:
    0.95, 0.67, 0.51, 0.42 s at 0.35, 0.50, 0.65, 0.80 Hz; Fig. 5 (tau = 4 s) uses 1.34 s,
    while the table's 1.67 s for 0.25 Hz gives 0.42 (the paper is inconsistent there)."""
    for f, dt in ((0.35, 0.95), (0.50, 0.67), (0.65, 0.51), (0.80, 0.42), (0.25, 1.34)):
        assert dt * f == pytest.approx(1 / 3, abs=0.005)
    assert 1.67 * 0.25 == pytest.approx(0.4175)
    # with our reading the best trot's stance is k = 0.536 of the cycle
    assert Gait(PAPER_BEST_TROT).stance_fraction == pytest.approx(0.536)


@pytest.mark.parametrize("params", [PAPER_BEST_TROT, GaitParams(stride_radius_m=0.04),
                                    GaitParams(stride_radius_m=0.04, heel_offset_m=0.08),
                                    GaitParams(x_d_m=0.08, duty_cycle=0.3)])
def test_min_turn_radius(params):
    from soft_quad_gait.gaits import min_turn_radius_m
    lam = min_turn_radius_m(params)
    for sign in (1, -1):
        Gait(GaitParams(**{**params.to_dict(), "turn_radius_m": sign * lam * 1.001}))
        with pytest.raises(GaitError, match="tight|d_I"):
            Gait(GaitParams(**{**params.to_dict(), "turn_radius_m": sign * lam * 0.999}))
    if params.heel_offset_m == 0.08:
        assert lam < 0.40          # the paper's 40 cm turn with rho_I = 4 cm works with d = 8 cm


def test_min_turn_radius_in_error_message():
    with pytest.raises(GaitError, match=r"tightest feasible turn radius 0\.898 m"):
        Gait(GaitParams(turn_radius_m=0.5))
