"""A bag of the main job shows the robot: /robot_description once (recorded transient-local),
/tf at 30 Hz of sim time, and a second, independent reader (mcap + mcap_ros2) rebuilds a TF tree
connected from odom to every link of the URDF. The URDF's forward kinematics (yourdfpy) from the
recorded joint_states plus the recorded odom puts the heel discs where the recorded /tf does,
within 1 mm over the whole run; `soft_quad_analysis summary` reports the three topics."""
import io
import os
import subprocess
from collections import deque
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

REPO = Path(__file__).resolve().parents[2]
RUN = REPO / "scripts" / "run.sh"
TF_RATE_HZ = 30.0

pytestmark = pytest.mark.ros


def _stamp(h) -> int:
    return h.stamp.sec * 10**9 + h.stamp.nanosec


def _matrix(t, r) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat([r.x, r.y, r.z, r.w]).as_matrix()
    T[:3, 3] = [t.x, t.y, t.z]
    return T


def _read(bag: Path):
    """Every message of the topics the test needs, decoded by mcap_ros2 (not the project's reader)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out = {"/robot_description": [], "/tf": [], "/tf_static": [], "/joint_states": [], "/odom": []}
    with open(next(bag.glob("*.mcap")), "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, msg in reader.iter_decoded_messages(topics=list(out)):
            out[channel.topic].append(msg)
    return out


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    from sqtest import next_domain_id
    out = tmp_path_factory.mktemp("tfrun") / "run"
    env = dict(os.environ, ROS_DOMAIN_ID=str(next_domain_id()))
    p = subprocess.run(["bash", str(RUN), "--duration-s", "5", "--fast", "--no-video", "--out", str(out)],
                       capture_output=True, text=True, timeout=300, env=env)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    return out


def test_bag_has_description_once_and_tf_at_its_rate(run_dir):
    from rosbags.highlevel import AnyReader

    from soft_quad_analysis.bagio import default_typestore

    bag = run_dir / "bag"
    msgs = _read(bag)
    assert len(msgs["/robot_description"]) == 1
    urdf = msgs["/robot_description"][0].data
    assert urdf.lstrip().startswith("<?xml") and "<robot name=\"soft_quad\">" in urdf
    with AnyReader([bag], default_typestore=default_typestore()) as r:
        conn = next(c for c in r.connections if c.topic == "/robot_description")
        assert {q.durability.name for q in conn.ext.offered_qos_profiles} == {"TRANSIENT_LOCAL"}
    stamps = sorted({_stamp(m.transforms[0].header) for m in msgs["/tf"]})
    assert len(stamps) == len(msgs["/tf"])
    gaps = np.diff(stamps) * 1e-9
    assert np.allclose(gaps, 1 / TF_RATE_HZ, atol=1e-6), sorted(set(np.round(gaps, 6)))
    span = (stamps[-1] - stamps[0]) * 1e-9
    assert span > 4.0 and len(stamps) == pytest.approx(span * TF_RATE_HZ + 1, abs=1)
    # the summary reports them
    cli = subprocess.run([str(REPO / "ws/install/soft_quad_analysis/lib/soft_quad_analysis/soft_quad_analysis"),
                          "summary", str(bag)], capture_output=True, text=True, timeout=120)
    assert cli.returncode == 0, cli.stderr
    line = next(x for x in cli.stdout.splitlines() if x.startswith("robot model:"))
    assert "robot_description 1 message (transient-local)" in line and "/tf_static absent" in line, line
    assert f"/tf {len(stamps)} messages (" in line, line


def test_tf_tree_connects_odom_to_every_link(run_dir):
    import yourdfpy
    msgs = _read(run_dir / "bag")
    u = yourdfpy.URDF.load(io.StringIO(msgs["/robot_description"][0].data), load_meshes=False)
    links = set(u.link_map)
    for m in (msgs["/tf"][0], msgs["/tf"][len(msgs["/tf"]) // 2], msgs["/tf"][-1]):
        children = {}
        parent_of = {}
        for t in list(m.transforms) + [t for s in msgs["/tf_static"] for t in s.transforms]:
            assert t.child_frame_id not in parent_of, f"{t.child_frame_id} has two parents"
            parent_of[t.child_frame_id] = t.header.frame_id
            children.setdefault(t.header.frame_id, []).append(t.child_frame_id)
        seen, todo = {"odom"}, deque(["odom"])
        while todo:
            for c in children.get(todo.popleft(), []):
                seen.add(c)
                todo.append(c)
        assert links <= seen, sorted(links - seen)
        assert parent_of["base_link"] == "odom"
        # the tree is the URDF's
        assert {j.child: j.parent for j in u.robot.joints} == {c: p for c, p in parent_of.items() if c != "base_link"}


def test_urdf_fk_of_joint_states_matches_tf_heels(run_dir):
    import yourdfpy
    msgs = _read(run_dir / "bag")
    u = yourdfpy.URDF.load(io.StringIO(msgs["/robot_description"][0].data), load_meshes=False)
    js = {_stamp(m.header): m for m in msgs["/joint_states"]}
    odom = {_stamp(m.header): m for m in msgs["/odom"]}
    n = sum(1 for name in u.link_map if name.startswith("FR_disc"))
    heels = [f"{m}_disc{n - 1}" for m in ("FR", "FL", "BL", "BR")]
    seg = float(u.joint_map["FR_j1_y"].origin[2, 3])
    worst_pos = worst_heel = worst_rot = 0.0
    checked = 0
    for m in msgs["/tf"]:
        t = _stamp(m.transforms[0].header)
        if t not in js or t not in odom:
            continue
        rel = {x.child_frame_id: (x.header.frame_id, _matrix(x.transform.translation, x.transform.rotation))
               for x in m.transforms}

        def world(frame, rel=rel):
            T = np.eye(4)
            while frame != "odom":
                parent, Tp = rel[frame]
                T = Tp @ T
                frame = parent
            return T
        o = odom[t].pose.pose
        T_odom = _matrix(o.position, o.orientation)
        u.update_cfg(dict(zip(js[t].name, js[t].position)))
        for h in heels:
            T_fk = T_odom @ u.get_transform(h, "base_link")
            T_tf = world(h)
            worst_pos = max(worst_pos, float(np.linalg.norm(T_fk[:3, 3] - T_tf[:3, 3])))
            tip = np.array([0, 0, seg, 1.0])
            worst_heel = max(worst_heel, float(np.linalg.norm((T_fk @ tip - T_tf @ tip)[:3])))
            worst_rot = max(worst_rot, float(np.linalg.norm(
                Rotation.from_matrix(T_fk[:3, :3].T @ T_tf[:3, :3]).as_rotvec())))
        checked += 1
    assert checked >= 0.9 * len(msgs["/tf"]) and checked > 100, (checked, len(msgs["/tf"]))
    print(f"{checked} /tf messages: heel discs within {worst_pos:.2e} m, heel points within "
          f"{worst_heel:.2e} m, orientations within {worst_rot:.2e} rad")
    assert worst_pos < 1e-3 and worst_heel < 1e-3, (worst_pos, worst_heel)
    assert worst_rot < 1e-3
