"""The robot model for RViz/Foxglove: the URDF parses with an independent library (yourdfpy),
has a visual for every disc and the couplers and no machine paths; ``soft_quad_sim urdf``
prints it without a simulator; each engine's link poses agree with the URDF's forward
kinematics of its joint states."""
import io
import subprocess
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yourdfpy

import sqtest
from soft_quad_sim import model as M
from soft_quad_sim.config import SimConfig
from soft_quad_sim.engine import make_engine


def _urdf(text: str) -> yourdfpy.URDF:
    return yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=True, load_meshes=False)


def test_urdf_parses_with_visuals_and_no_paths():
    cfg = SimConfig()
    text = M.build_urdf(cfg)
    u = _urdf(text)
    names = [name for name, _ in M.link_tree(cfg)]
    assert sorted(u.link_map) == sorted(names)
    assert len(names) == 5 * cfg.discs_per_module + 2
    for name in names:
        link = u.link_map[name]
        assert link.visuals and link.visuals[0].geometry is not None, name
        g = link.visuals[0].geometry
        assert (g.box if name in ("base_link", "back_coupler") else g.cylinder) is not None, name
    # the tree of the URDF is link_tree's
    parents = {j.child: j.parent for j in u.robot.joints}
    assert {c: p for c, p in M.link_tree(cfg) if p} == parents
    assert u.base_link == "base_link"
    # nothing that names a file of this machine (no meshes, no package:// or absolute paths)
    root = ET.fromstring(text)
    assert not [e for e in root.iter() if "filename" in e.attrib]
    assert "/work" not in text and "/tmp" not in text and "file:" not in text


def test_cli_prints_the_same_urdf(tmp_path):
    exe = sqtest.ws_exe("soft_quad_sim", "soft_quad_sim")
    p = subprocess.run([str(exe), "urdf"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == M.build_urdf(SimConfig()).strip()
    out = tmp_path / "robot.urdf"
    assert subprocess.run([str(exe), "urdf", "-o", str(out)], timeout=60).returncode == 0
    assert out.read_text().strip() == p.stdout.strip()
    bad = tmp_path / "bad.yaml"
    bad.write_text("module_length_m: -1\n")
    p = subprocess.run([str(exe), "urdf", "--config", str(bad)], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "bad configuration" in p.stderr and not p.stdout


def _matrix(pos, quat):
    from scipy.spatial.transform import Rotation
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(quat).as_matrix()
    T[:3, 3] = pos
    return T


@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
def test_engine_link_poses_match_urdf_fk(engine):
    cfg = SimConfig()
    cfg.engine = engine
    u = _urdf(M.build_urdf(cfg))
    with make_engine(cfg) as sim:
        th = np.array([0.3, -1.0, 2.0, -2.5, 0.4])
        ph = np.array([0.8, 1.1, 0.5, 0.9, 0.3])
        sim.set_curves(th, ph)
        sim.step(240)               # bent, moving, on the floor
        names, q, _ = sim.joint_states()
        pos, quat = sim.link_poses()
        assert pos.shape == (len(sim.link_names), 3) and quat.shape == (len(sim.link_names), 4)
        assert np.allclose(np.linalg.norm(quat, axis=1), 1.0, atol=1e-9)
        bp, bq = sim.base_pose()
        assert np.allclose(pos[0], bp) and abs(abs(np.dot(quat[0], bq)) - 1) < 1e-9
        u.update_cfg(dict(zip(names, q)))
        T_base = _matrix(bp, bq)
        worst = 0.0
        for i, link in enumerate(sim.link_names):
            T = T_base @ u.get_transform(link, "base_link")
            worst = max(worst, float(np.linalg.norm(T[:3, 3] - pos[i])))
            assert np.allclose(T[:3, :3], _matrix(pos[i], quat[i])[:3, :3], atol=1e-5), link
        assert worst < 1e-5, f"{engine}: link positions differ from the URDF FK by {worst:.2e} m"
        # the heel: one disc length along the last disc's axis
        heels = sim.heel_positions()
        seg = cfg.module_length_m / cfg.discs_per_module
        for j, heel in enumerate(heels):
            i = sim.link_names.index(f"{M.MODULE_NAMES[j]}_disc{cfg.discs_per_module - 1}")
            tip = pos[i] + _matrix(pos[i], quat[i])[:3, 2] * seg
            assert np.linalg.norm(tip - heel) < 1e-5
