"""Why the crawls at omega_d = pi/2 veer: their yaw under mirroring and tiny perturbations.

    python benchmarks/crawl_yaw.py [--omega 1.5708] [--freqs 0.5 0.75 1.0] [--duration 20]
                                   [--engines pybullet mujoco] [--variants base mirror ...] [--phases]

Each crawl is ``soft_quad_gait.gaits.crawl_params(omega_d, f)`` run by the
trial API (``soft_quad_sim.trial``) in these variants:

* ``base``: as ``scripts/reproduce.sh`` runs it;
* ``mirror``: the same crawl mirrored left-right, i.e. FR+BL omega_d / 2 pi of
  a cycle behind FL+BR instead of the reverse (the crawl of 2 pi - omega_d);
  on a left-right symmetric model its yaw is the base run's with the sign
  flipped, whatever the cause;
* ``yaw+`` / ``yaw-``: the base crawl with the robot turned by +-1e-3 rad
  about z before it settles;
* ``dt300``: the base crawl at a 1/300 s time step instead of 1/240 s.

Printed: the heading rate over the first 10 s (the measure of
``REPRODUCTION.md``) and over the whole run [deg/s] per variant; per run the
net displacement along the initial heading and the lateral drift [m], the
per-cycle heading change (mean +- standard deviation over the cycles [deg]),
the mean heading rate in each quarter of the cycle (at omega_d = pi/2: FL+BR
swinging, four limbs down (two quarters), FR+BL swinging) and the share of
samples with the body on the floor and with 2, 3 or 4 feet down; with
``--phases``, for the base runs, per eighth of the cycle: heading rate, roll,
pitch, each limb's share on the floor and the fastest heel slide.
A bias of the gait shows as a heading rate that keeps its sign and size
under the tiny perturbations and flips with the mirror; an instability of a
straight crawl as one whose sign or size follows the perturbations.
The trials are deterministic (no random input on flat ground), so a seed is
no perturbation here.
"""
import argparse
import math
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np

YAW_EPS = 1e-3


def _one(args):
    omega, f, duration, engine, variant = args
    from soft_quad_gait import gaits as G
    from soft_quad_sim import trial as T
    from soft_quad_sim.config import SimConfig
    from soft_quad_sim.engine import make_engine

    p = G.crawl_params(omega, f)
    cfg = SimConfig(engine=engine, time_step_s=(1.0 / 300.0 if variant == "dt300" else 1.0 / 240.0))
    factory = None
    if variant in ("yaw+", "yaw-"):
        eps = YAW_EPS if variant == "yaw+" else -YAW_EPS

        def factory(c, eps=eps):
            sim = make_engine(c)
            orig = sim._reset_pose

            def reset_pose(q, clearance_m):
                orig(q, clearance_m)
                _turn(sim, eps)
            sim._reset_pose = reset_pose
            return sim
    gait_cls = T.Gait
    if variant == "mirror":
        class Mirrored(G.Gait):
            def __init__(self, params):
                super().__init__(params)
                w = self.phase_delay[1]
                self.phase_delay = np.array([w, 0.0, w, 0.0])     # FR+BL behind FL+BR
        T.Gait = Mirrored
    try:
        r = T.run_trial(p, duration_s=duration, config=cfg, sim_factory=factory)
    finally:
        T.Gait = gait_cls
    out = {"omega": omega, "f": f, "engine": engine, "variant": variant, "outcome": r.outcome}
    if r.outcome not in ("ok", "fell") or len(r.time_s) < 3:
        return out
    t, yaw, xy = r.time_s, r.yaw_rad - r.yaw_rad[0], r.path_xy
    tau = 1.0 / f
    i10 = int(np.searchsorted(t, min(10.0, t[-1])))
    i10 = min(i10, len(t) - 1)
    out["rate10"] = math.degrees(yaw[i10] / t[i10])
    out["rate"] = math.degrees(yaw[-1] / t[-1])
    h0 = r.yaw_rad[0]
    d = xy[-1] - xy[0]
    out["net"] = float(d[0] * math.cos(h0) + d[1] * math.sin(h0))
    out["drift"] = float(-d[0] * math.sin(h0) + d[1] * math.cos(h0))
    ncyc = int(t[-1] / tau)
    cyc = np.interp(np.arange(ncyc + 1) * tau, t, yaw)
    dc = np.degrees(np.diff(cyc))
    out["cyc_mean"], out["cyc_std"] = float(dc.mean()), float(dc.std())
    # mean heading rate per quarter of the cycle (gait phase u = t / tau mod 1)
    dyaw = np.diff(yaw)
    u = np.mod(0.5 * (t[1:] + t[:-1]) / tau, 1.0)
    q = np.minimum((u * 4).astype(int), 3)
    dt = np.diff(t)
    out["quarters"] = [float(np.degrees(dyaw[q == k].sum() / dt[q == k].sum())) for k in range(4)]
    tr = r.trajectory
    out["body"] = float(np.mean(tr.body_on_ground)) if len(tr) else float("nan")
    out["feet"] = [float(np.mean(tr.foot_contact.sum(axis=1) == k)) for k in range(5)] if len(tr) else []
    out["phases"] = _phases(tr, tau) if len(tr) > 3 else []
    return out


def _phases(tr, tau, nbins=8):
    """Per 1/nbins of the cycle, after the first two cycles: mean heading rate [deg/s], roll, pitch [deg]
    (REP-103: pitch < 0 = nose up), each limb's share of samples on the floor, and the fastest mean
    horizontal heel slide of a limb on the floor [cm/s]."""
    t = tr.time_s
    keep = t >= 2 * tau
    u = np.mod(t / tau, 1.0)
    b = np.minimum((u * nbins).astype(int), nbins - 1)
    rate = np.gradient(tr.yaw_rad, t)
    hv = np.gradient(tr.heel_xyz[:, :, :2], t, axis=0)
    slide = np.hypot(hv[..., 0], hv[..., 1])
    rows = []
    for k in range(nbins):
        m = keep & (b == k)
        if not m.any():
            continue
        con = tr.foot_contact[m]
        sl = [float(slide[m & tr.foot_contact[:, j], j].mean()) if (m & tr.foot_contact[:, j]).any() else 0.0
              for j in range(4)]
        rows.append({"u0": k / nbins, "u1": (k + 1) / nbins, "rate": float(np.degrees(rate[m].mean())),
                     "roll": float(np.degrees(tr.roll_rad[m].mean())),
                     "pitch": float(np.degrees(tr.pitch_rad[m].mean())),
                     "contact": [float(x) for x in con.mean(axis=0)], "slide": 100.0 * max(sl)})
    return rows


def _turn(sim, eps):
    """Turn the robot's base by eps [rad] about the world z axis (PyBullet or MuJoCo engine)."""
    c, s = math.cos(eps / 2), math.sin(eps / 2)
    if hasattr(sim, "_robot"):        # PyBullet
        p, cid = sim._p, sim._cid
        pos, orn = p.getBasePositionAndOrientation(sim._robot, physicsClientId=cid)
        x, y, z, w = orn
        # q_z * q, q_z = (0, 0, s, c)
        qn = (c * x - s * y, c * y + s * x, c * z + s * w, c * w - s * z)
        p.resetBasePositionAndOrientation(sim._robot, pos, qn, physicsClientId=cid)
    else:                             # MuJoCo: qpos[3:7] = (w, x, y, z)
        d = sim._d
        w, x, y, z = d.qpos[3:7]
        d.qpos[3:7] = (c * w - s * z, c * x - s * y, c * y + s * x, c * z + s * w)
        import mujoco
        mujoco.mj_forward(sim._m, d)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--omega", type=float, default=math.pi / 2)
    ap.add_argument("--freqs", type=float, nargs="+", default=[0.5, 0.75, 1.0])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--engines", nargs="+", default=["pybullet"])
    ap.add_argument("--variants", nargs="+", default=["base", "mirror", "yaw+", "yaw-", "dt300"])
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    ap.add_argument("--phases", action="store_true", help="also print the base runs' per-phase table")
    a = ap.parse_args()
    jobs = [(a.omega, f, a.duration, e, v) for e in a.engines for f in a.freqs for v in a.variants]
    with ProcessPoolExecutor(max_workers=a.workers) as ex:
        rows = list(ex.map(_one, jobs))
    print(f"Crawls at omega_d = {a.omega:.4f} rad, {a.duration:g} s each after the settle: heading rate "
          "[deg/s] over the first 10 s (over the whole run):")
    print()
    print("| engine | variant | " + " | ".join(f"f = {f:g} Hz" for f in a.freqs) + " |")
    print("|---|---|" + "---|" * len(a.freqs))
    by = {(r["engine"], r["variant"], r["f"]): r for r in rows}
    for e in a.engines:
        for v in a.variants:
            cells = []
            for f in a.freqs:
                r = by[(e, v, f)]
                cells.append(f"{r['rate10']:+.1f} ({r['rate']:+.1f})" if "rate10" in r else r["outcome"])
            print(f"| {e} | {v} | " + " | ".join(cells) + " |")
    print()
    print("Every run: net displacement along the initial heading / lateral drift [m], per-cycle heading change "
          "[deg], mean heading rate per quarter cycle [deg/s], share of samples with the body on the floor and "
          "with 2 / 3 / 4 feet down:")
    print()
    print("| engine | f [Hz] | variant | net / drift [m] | per cycle | quarters [deg/s] | body on floor | "
          "feet down 2/3/4 |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        head = f"| {r['engine']} | {r['f']:g} | {r['variant']} |"
        if "rate10" not in r:
            print(head + f" {r['outcome']} | | | | |")
            continue
        qs = " / ".join(f"{x:+.1f}" for x in r["quarters"])
        feet = " / ".join(f"{x:.2f}" for x in r["feet"][2:]) if r["feet"] else ""
        print(head + f" {r['net']:+.2f} / {r['drift']:+.2f} | {r['cyc_mean']:+.1f} +- {r['cyc_std']:.1f} | {qs} | "
              f"{r['body']:.2f} | {feet} |" + ("" if r["outcome"] == "ok" else f" ({r['outcome']})"))
    if a.phases:
        for e in a.engines:
            for f in a.freqs:
                r = by.get((e, "base", f))
                if not r or not r.get("phases"):
                    continue
                print()
                print(f"{e}, f = {f:g} Hz, base: per eighth of the cycle (u = t f mod 1; FR+BL swing in "
                      "[3/4, 1), FL+BR in [0, 1/4) at omega_d = pi/2), after the first two cycles:")
                print()
                print("| u | heading rate [deg/s] | roll [deg] | pitch [deg] | on the floor FR / FL / BL / BR | "
                      "fastest heel slide on the floor [cm/s] |")
                print("|---|---|---|---|---|---|")
                for ph in r["phases"]:
                    print(f"| [{ph['u0']:.3f}, {ph['u1']:.3f}) | {ph['rate']:+.1f} | {ph['roll']:+.1f} | "
                          f"{ph['pitch']:+.1f} | " + " / ".join(f"{x:.2f}" for x in ph["contact"])
                          + f" | {ph['slide']:.0f} |")

if __name__ == "__main__":
    main()
