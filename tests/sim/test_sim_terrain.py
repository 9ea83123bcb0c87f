"""Terrain (ROS-free): generation from the seed, statistics, validation, the same ground in both
engines, the start pose on the local ground, standing on a slope, the best trot uphill."""
import dataclasses
import math

import numpy as np
import pytest

from soft_quad_core.measures import MeasureError, slope_progress
from soft_quad_sim.config import SimConfig
from soft_quad_sim.engine import make_engine
from soft_quad_sim.terrain import MAX_SLOPE_RAD, Terrain, as_terrain, parse_spec
from soft_quad_sim.trial import run_trial

ENGINES = ["pybullet", "mujoco"]
SPECS = ["flat", "slope:0.3", "slope:0.2,uphill_rad=0.7", "clutter:0.03", "rough:0.01"]


@pytest.fixture(params=ENGINES)
def engine(request):
    return request.param


# -- generation -----------------------------------------------------------------------------
def test_each_kind_is_deterministic_from_its_seed():
    a, b = parse_spec("rough:0.01,seed=4"), parse_spec("rough:0.01,seed=4")
    assert np.array_equal(a.heightfield(), b.heightfield())
    assert not np.array_equal(a.heightfield(), parse_spec("rough:0.01,seed=5").heightfield())
    c1, c2 = parse_spec("clutter:0.03,seed=2").boxes(), parse_spec("clutter:0.03,seed=2").boxes()
    assert c1 == c2 and len(c1) == Terrain().count
    assert c1 != parse_spec("clutter:0.03,seed=3").boxes()


def test_heightfield_matches_configured_statistics():
    t = parse_spec("rough:0.015,correlation_m=0.08,resolution_m=0.02,extent_m=8,seed=1")
    h = t.heightfield()
    assert h.shape == (t.grid_points, t.grid_points)
    assert abs(h.mean()) < 1e-12
    assert h.std() == pytest.approx(0.015, rel=1e-9)
    # autocorrelation of Gaussian-smoothed white noise: exp(-d^2 / (4 corr^2)), periodic grid
    f = np.fft.fft2(h)
    acf = np.real(np.fft.ifft2(f * np.conj(f))) / h.size / h.var()
    for lag_m in (0.04, 0.08, 0.16):
        k = int(round(lag_m / t.resolution_m))
        measured = 0.5 * (acf[0, k] + acf[k, 0])
        assert measured == pytest.approx(math.exp(-lag_m ** 2 / (4 * 0.08 ** 2)), abs=0.08), lag_m
    # the heights between grid points interpolate the grid
    g = t.grid_axis()
    assert t.height(g[10], g[20]) == pytest.approx(h[20, 10])
    x = 0.5 * (g[10] + g[11])
    assert t.height(x, g[20]) == pytest.approx(0.5 * (h[20, 10] + h[20, 11]))


def test_clutter_boxes_within_configured_ranges():
    t = parse_spec("clutter:0.04,count=200,height_min_m=0.01,size_min_m=0.02,size_max_m=0.05,area_m=2")
    bs = t.boxes()
    assert len(bs) == 200
    for b in bs:
        assert 0.01 <= b.h <= 0.04 and 0.02 <= b.sx <= 0.05 and 0.02 <= b.sy <= 0.05
        assert abs(b.x) <= 1.0 and abs(b.y) <= 1.0
        assert t.height(b.x, b.y) >= b.h - 1e-12


def test_slope_geometry():
    t = parse_spec("slope:0.3,uphill_rad=0.5")
    R = t.tilt_matrix()
    assert np.allclose(R @ [0, 0, 1], t.normal)
    assert abs(t.uphill_unit @ t.normal) < 1e-12
    # uphill along the azimuth: the ground rises by tan(slope) per metre
    assert t.height(math.cos(0.5), math.sin(0.5)) == pytest.approx(math.tan(0.3))
    assert t.height(-math.sin(0.5), math.cos(0.5)) == pytest.approx(0.0, abs=1e-12)


# -- validation --------------------------------------------------------------------------------
@pytest.mark.parametrize("spec, words", [
    ("rough:nan", "not finite"), ("rough:-0.01", "amplitude_m must be >= 0"),
    ("slope:1.1", "0-60 deg"), ("slope:inf", "not finite"), ("slope:-0.1", "slope_rad must be in"),
    ("hill", "kind must be one of"), ("flat:3", "takes no value"), ("slope:0.1,foo=2", "unknown terrain keys"),
    ("clutter:0.02,count=2.5", "must be an integer"), ("rough:0.01,resolution_m=0.001", "too large"),
    ("slope:abc", "not a number"), ("clutter:0.01,height_min_m=0.02", "exceeds height_max_m"),
    ("", "non-empty"),
])
def test_bad_terrain_refused_with_clear_message(spec, words):
    with pytest.raises(ValueError, match=words):
        parse_spec(spec)


def test_bad_terrain_refused_everywhere():
    assert MAX_SLOPE_RAD == pytest.approx(math.radians(60))
    with pytest.raises(ValueError, match="amplitude_m must be >= 0"):
        SimConfig.from_dict({"terrain": {"kind": "rough", "amplitude_m": -1.0}})
    with pytest.raises(ValueError, match="0-60 deg"):
        SimConfig(terrain="slope:1.2")
    with pytest.raises(ValueError, match="not finite"):
        Terrain(kind="slope", slope_rad=float("nan")).validate()
    from soft_quad_gait.gaits import PAPER_BEST_TROT
    r = run_trial(PAPER_BEST_TROT, duration_s=1.0, terrain="slope:2")
    assert r.outcome == "invalid" and "0-60 deg" in r.message


def test_config_round_trip_and_flat_dict_unchanged(tmp_path):
    cfg = SimConfig(terrain="rough:0.02,seed=7")
    back = SimConfig.from_dict(cfg.to_dict())
    assert back.terrain == cfg.terrain
    assert "terrain" not in SimConfig().to_dict()    # flat: the dict (sweep hashes) of a config without terrain
    p = tmp_path / "sim.yaml"
    p.write_text("sim:\n  friction: 0.6\n  terrain:\n    kind: slope\n    slope_rad: 0.17\n    friction: 0.9\n")
    y = SimConfig.from_yaml(p)
    assert y.terrain.kind == "slope" and y.terrain.slope_rad == 0.17
    assert y.ground_mu == 0.9 and y.mu_effective == pytest.approx(0.9 * 1.08)
    assert SimConfig().ground_mu == 0.6                   # the paper's mu by default
    assert as_terrain(y.terrain.spec()) == y.terrain
    assert dataclasses.replace(SimConfig(), terrain="clutter:0.01").terrain.kind == "clutter"


def test_slope_progress_measure():
    a = 0.2
    u = np.array([math.cos(a), 0, math.sin(a)])
    p = np.array([[0, 0, 0.1], [0.5, 0.1, 0.1 + 0.5 * math.tan(a)]])
    prog, dz = slope_progress(p, a, 0.0)
    assert prog == pytest.approx(0.5 / math.cos(a)) and dz == pytest.approx(0.5 * math.tan(a))
    assert slope_progress(p[::-1], a, 0.0)[0] == pytest.approx(-prog)
    assert prog == pytest.approx((p[1] - p[0]) @ u)
    with pytest.raises(MeasureError):
        slope_progress(p[:1], a)
    with pytest.raises(MeasureError):
        slope_progress(p, float("nan"))


# -- both engines ------------------------------------------------------------------------------
def _ray_heights(sim, xy) -> np.ndarray:
    """Height of the engine's ground (robot excluded) straight below each (x, y)."""
    if sim.name == "pybullet":
        import pybullet as p
        hits = p.rayTestBatch([[x, y, 2.0] for x, y in xy], [[x, y, -2.0] for x, y in xy],
                              physicsClientId=sim._cid)
        return np.array([h[3][2] if h[0] in sim._ground else np.nan for h in hits])
    import mujoco
    gid = np.zeros(1, dtype=np.int32)
    group0 = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)   # the ground's geom group (robot geoms: 1, 3)
    out = []
    for x, y in xy:
        d = mujoco.mj_ray(sim._m, sim._d, np.array([x, y, 2.0]), np.array([0.0, 0.0, -1.0]), group0, 1, -1, gid)
        out.append(2.0 - d if d >= 0 else np.nan)
    return np.array(out)


@pytest.mark.parametrize("spec", SPECS)
def test_engine_builds_the_configured_ground(engine, spec):
    cfg = SimConfig(engine=engine, terrain=spec)
    xy = np.random.default_rng(0).uniform(-1.5, 1.5, size=(150, 2))
    with make_engine(cfg) as sim:
        z = _ray_heights(sim, xy)
        ref = cfg.terrain.height(xy[:, 0], xy[:, 1])
        # rough: the engines triangulate the cells, the query is bilinear
        assert np.max(np.abs(z - ref)) < (5e-4 if cfg.terrain.kind == "rough" else 1e-6)
        # the start pose on the local ground: no colliding part below it, the lowest one close above
        heels = sim.heel_positions()
        clear = heels[:, 2] - cfg.terrain.height(heels[:, 0], heels[:, 1])
        assert np.all(clear > 0.0) and np.min(clear) < 0.03
        sim.step(240)
        contact, force = sim.foot_contacts()
        # contacts with the terrain's bodies are reported; on even ground it stands on its four limbs
        # (on rough ground or among boxes a limb may hang over a dip or off a box edge)
        assert np.all(force[contact] > 0) and np.all(np.isfinite(force))
        if cfg.terrain.kind in ("flat", "slope"):
            assert contact.all() and not sim.body_contact()
        else:
            assert contact.sum() >= 2


def test_start_pose_on_a_box_under_the_robot(engine):
    # one tall box under the robot's origin
    t = "clutter:0.05,count=1,height_min_m=0.05,size_min_m=0.5,size_max_m=0.5,area_m=0.1"
    cfg = SimConfig(engine=engine, terrain=t)
    with make_engine(cfg) as sim:
        heels = sim.heel_positions()
        clear = heels[:, 2] - cfg.terrain.height(heels[:, 0], heels[:, 1])
        assert np.all(clear > 0) and np.min(clear) < 0.03
        base = sim.base_pose()[0][2]
    with make_engine(SimConfig(engine=engine)) as flat:
        assert base == pytest.approx(flat.base_pose()[0][2] + 0.05, abs=0.01)


# -- physics -----------------------------------------------------------------------------------
def _slide_m(engine: str, deg: float) -> float:
    """Slide of the body centre along the slope [m] in 3 s after 1 s of settling, gait off (stance held)."""
    cfg = SimConfig(engine=engine, terrain=f"slope:{math.radians(deg)}")
    with make_engine(cfg) as sim:
        sim.step(240)
        c0 = sim.centre_position()
        sim.step(720)
        return float((sim.centre_position() - c0) @ cfg.terrain.uphill_unit)


def test_stands_on_a_slope_up_to_the_friction_angle_pybullet():
    """PyBullet: no slide up to 30 deg, slides beyond atan(mu_eff) = 32.9 deg (measured limit 30-32 deg)."""
    friction_angle = math.degrees(math.atan(SimConfig().mu_effective))
    assert friction_angle == pytest.approx(32.9, abs=0.1)
    for deg in (10.0, 20.0, 30.0):
        assert abs(_slide_m("pybullet", deg)) < 0.002, deg
    assert _slide_m("pybullet", friction_angle + 1.5) < -0.5


def test_stands_on_a_slope_mujoco_creeps():
    """MuJoCo's soft friction lets the standing robot creep a few mm/s below the friction angle, and it
    slides away beyond it (measured: 15 mm at 20 deg, 30 mm at 32 deg, 0.6 m at 33 deg over 3 s)."""
    assert abs(_slide_m("mujoco", 0.0)) < 1e-4
    assert -0.05 < _slide_m("mujoco", 20.0) < 0.0
    assert _slide_m("mujoco", 34.5) < -0.5


def test_best_trot_on_gentle_slopes_pybullet():
    """5 deg: the best trot climbs; 10 deg: measured (and reported) with consistent progress and height."""
    from soft_quad_gait.gaits import PAPER_BEST_TROT
    r5 = run_trial(PAPER_BEST_TROT, duration_s=10.0, terrain=f"slope:{math.radians(5)}")
    assert r5.outcome == "ok" and r5.slope_progress_m > 0.05 and r5.height_gained_m > 0
    assert r5.terrain.startswith("slope:0.0872665")
    r10 = run_trial(PAPER_BEST_TROT, duration_s=10.0, terrain=f"slope:{math.radians(10)}")
    assert r10.outcome in ("ok", "fell") and math.isfinite(r10.slope_progress_m)
    # the body stays at its height above the plane: height gained = progress x sin(slope)
    for r, deg in ((r5, 5), (r10, 10)):
        assert r.height_gained_m == pytest.approx(r.slope_progress_m * math.sin(math.radians(deg)), abs=0.03)
        assert r.pitch_max_rad < math.radians(30)     # pitch relative to the incline


def test_terrain_study_verdicts_and_headless_gif(tmp_path):
    from soft_quad_sim import terrain_study as TS
    assert TS.verdict({"outcome": "ok", "kind": "slope", "slope_deg": 5.0, "speed_mps": 0.02}) == "climbs"
    assert TS.verdict({"outcome": "ok", "kind": "slope", "slope_deg": 10.0, "speed_mps": -0.01}) == "slides back"
    assert TS.verdict({"outcome": "ok", "kind": "rough", "speed_mps": 0.001}) == "stalls"
    assert TS.verdict({"outcome": "fell", "kind": "rough", "speed_mps": 0.05}) == "fell"
    rows = [{"slope_deg": d, "outcome": "ok", "kind": "slope", "speed_mps": v} for d, v in ((0, .06), (5, .02),
                                                                                           (10, -.01))]
    assert TS.stops_at(rows, "slope_deg") == 10
    assert any("stops climbing at 10" in line for line in TS.slope_table(rows, 0.648))
    gif = tmp_path / "rough.gif"
    assert TS.render_gif("rough:0.01", gif, duration_s=0.3, fps=10, width=64, height=48) == 3
    import imageio.v2 as imageio
    frames = imageio.mimread(gif)
    assert len(frames) == 3 and frames[0].shape[:2] == (48, 64)
