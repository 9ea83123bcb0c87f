"""What /tf costs the sim: CPU per message and per simulated second, beside the physics.

    source scripts/env.sh
    flock /tmp/soft_quad_cpu.lock python benchmarks/tf_cost.py [--messages 300]

For each engine: the CPU time (process time, so load on other cores does not
count) of one /tf message as the sim node builds it (``SimEngine.link_poses``,
the poses relative to the URDF parents, the pre-serialised CDR bytes of
``soft_quad_core.tfmsg``), the same for a TFMessage built as Python message
objects and serialised by rclpy (what a naive publisher would do), and one
physics step. Printed: microseconds per message, CPU per simulated second at
the sim's default rate (30 Hz) and that as a fraction of the physics' own CPU
per simulated second (a ratio measured in one run, robust to the machine's load).
"""
from __future__ import annotations

import argparse
import time

from soft_quad_core.frames import parent_indices, relative_to_parents
from soft_quad_core.tfmsg import TfMessageTemplate
from soft_quad_sim.config import SimConfig
from soft_quad_sim.engine import make_engine

TF_RATE_HZ = 30.0


def _cpu(fn, n: int) -> float:
    t0 = time.process_time()
    for _ in range(n):
        fn()
    return (time.process_time() - t0) / n


def naive_message(parents, children, stamp, rp, rq):
    from geometry_msgs.msg import TransformStamped
    from rclpy.serialization import serialize_message
    from tf2_msgs.msg import TFMessage
    m = TFMessage()
    for p, c, t, q in zip(parents, children, rp.tolist(), rq.tolist()):
        x = TransformStamped()
        x.header.frame_id, x.child_frame_id = p, c
        x.header.stamp.sec, x.header.stamp.nanosec = stamp
        tr, r = x.transform.translation, x.transform.rotation
        tr.x, tr.y, tr.z = t
        r.x, r.y, r.z, r.w = q
        m.transforms.append(x)
    return serialize_message(m)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--messages", type=int, default=300)
    a = ap.parse_args()
    print(f"{'engine':9s} {'links':>5s} {'/tf msg [us]':>12s} {'naive [us]':>11s} {'step [us]':>10s} "
          f"{'/tf CPU per sim s [ms]':>22s} {'vs physics':>10s}")
    for engine in ("pybullet", "mujoco"):
        cfg = SimConfig()
        cfg.engine = engine
        with make_engine(cfg) as sim:
            sim.step(240)
            parents = ["odom"] + sim.link_parents[1:]
            idx = parent_indices(sim.link_names, sim.link_parents)
            tmpl = TfMessageTemplate(parents, sim.link_names)

            def tf(sim=sim, idx=idx, tmpl=tmpl):
                pos, quat = sim.link_poses()
                rp, rq = relative_to_parents(pos, quat, idx)
                return tmpl.serialize(1_000_000_000, rp, rq)

            def naive(sim=sim, idx=idx, parents=parents):
                pos, quat = sim.link_poses()
                rp, rq = relative_to_parents(pos, quat, idx)
                return naive_message(parents, sim.link_names, (1, 0), rp, rq)
            t_tf = _cpu(tf, a.messages)
            t_naive = _cpu(naive, max(20, a.messages // 5))
            t_step = _cpu(lambda: sim.step(1), a.messages)
            per_sim_s = t_tf * TF_RATE_HZ
            physics = t_step / cfg.time_step_s
            print(f"{engine:9s} {len(sim.link_names):5d} {t_tf * 1e6:12.0f} {t_naive * 1e6:11.0f} "
                  f"{t_step * 1e6:10.0f} {per_sim_s * 1e3:22.2f} {per_sim_s / physics:10.1%}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
