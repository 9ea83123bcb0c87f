"""soft_quad_sim.replay: the GIF of recorded states, rendered in one process or in several, is the same."""
import numpy as np
import pytest
from PIL import Image

from soft_quad_sim import replay


def _states(n=5):
    from soft_quad_sim.pybullet_engine import PyBulletSim
    e = PyBulletSim(None)
    try:
        names = e.joint_names
    finally:
        e.close()
    return [((0.02 * k, 0.0, 0.12), (0.0, 0.0, np.sin(0.1 * k), np.cos(0.1 * k)),
             {name: 0.05 * k * (-1) ** i for i, name in enumerate(names)}) for k in range(n)]


def _frames(path):
    im = Image.open(path)
    out = []
    for k in range(im.n_frames):
        im.seek(k)
        out.append((np.asarray(im.convert("RGB")), im.info.get("duration")))
    return out


def test_gif_from_states_same_with_worker_processes(tmp_path):
    states = _states()
    one, two = tmp_path / "one.gif", tmp_path / "two.gif"
    assert replay.render_gif(states, one, fps=10, width=64, height=48) == 5
    assert replay.render_gif(states, two, fps=10, width=64, height=48, workers=2) == 5
    a, b = _frames(one), _frames(two)
    assert len(a) == len(b) == 5
    for (fa, da), (fb, db) in zip(a, b):
        assert np.array_equal(fa, fb) and da == db == 100      # 1 / fps, in the GIF's 10 ms units
    assert not np.array_equal(a[0][0], a[-1][0])                # the robot moved between the states
    with pytest.raises(ValueError):
        replay.render_gif([], tmp_path / "none.gif")


def test_frame_indices_pick_the_latest_state_at_each_frame_time():
    assert replay.frame_indices([0.0, 0.05, 0.1, 0.2], 10.0) == [0, 2, 3]
    with pytest.raises(ValueError):
        replay.frame_indices([0.0], 0.0)


def test_gif_frame_ms_is_milliseconds_in_gif_units():
    """imageio/Pillow take a GIF frame's duration in ms, in the format's 10 ms units."""
    from soft_quad_sim.replay import gif_frame_ms
    assert gif_frame_ms(15.0) == 70 and gif_frame_ms(5.0) == 200 and gif_frame_ms(10.0) == 100
    assert gif_frame_ms(1000.0) == 10            # the shortest delay a GIF holds
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError):
            gif_frame_ms(bad)


@pytest.mark.parametrize("terrain", ["flat", "slope:0.3,uphill_rad=0.7", "clutter"])
def test_frames_match_tinyrenderers_own_ground(terrain):
    """PyBulletSim.render_rgb draws the ground plane itself (TinyRenderer draws the rest): against
    TinyRenderer's own frame of the same scene only pixels along the squares' edges differ."""
    import pybullet as p

    from soft_quad_sim.config import SimConfig
    from soft_quad_sim.pybullet_engine import PyBulletSim
    from soft_quad_sim.terrain import parse_spec

    sim = PyBulletSim(SimConfig(terrain=parse_spec(terrain)) if terrain != "flat" else SimConfig())
    try:
        sim.step(60)
        target = sim.centre_position()
        view = p.computeViewMatrixFromYawPitchRoll(target.tolist(), 1.0, 30.0, -30.0, 0.0, 2,
                                                   physicsClientId=sim._cid)
        proj = p.computeProjectionMatrixFOV(60.0, 320 / 240, 0.05, 10.0, physicsClientId=sim._cid)
        ref, seg = sim._tiny_frame(320, 240, view, proj)          # the plane drawn by TinyRenderer
        assert (seg == sim._plane).mean() > 0.5                    # the plane fills most of the frame
        ours = sim.render_rgb(320, 240)
        again = sim.render_rgb(320, 240)
    finally:
        sim.close()
    differ = (ours != ref).any(axis=2)
    assert differ.mean() < 0.05, differ.mean()
    assert np.array_equal(ours, again)
    # where they agree on the plane, both squares' colours are seen
    assert len({tuple(c) for c in ours[~differ & (seg == sim._plane)].reshape(-1, 3)}) == 2
