"""Render recorded robot states into a GIF, after a run (ROS-free).

The main job's ``--fast`` runs render no frames while the graph runs (the
sim's TinyRenderer frames would cost the graph most of its speed); the GIF
is made afterwards from the bag's ``odom`` (base pose) and ``joint_states``
(the 40 joint angles): the PyBullet model is posed at each recorded state
(:meth:`.pybullet_engine.PyBulletSim.set_state`, no stepping) and rendered
with the same camera as the sim node's live video.
"""
from __future__ import annotations

import bisect
import math
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from .engine import check_render_size

#: frames per simulated second of the sim node's live video (its ``record_fps`` default)
DEFAULT_FPS = 15.0


def gif_frame_ms(fps: float) -> int:
    """A GIF frame's delay for ``fps`` frames per second [ms]: GIF delays are in 10 ms units.

    imageio's GIF writer (Pillow) takes ``duration`` in milliseconds; a delay given in seconds
    (0.0667) is written as no delay at all, and viewers then play the frames as fast as they can.
    """
    if not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be positive and finite, got {fps}")
    return 10 * max(1, round(100.0 / fps))


def frame_indices(stamps_s: Sequence[float], fps: float) -> list[int]:
    """Index of the state shown in each frame: the latest state at or before k / fps, k = 0, 1, ...

    ``stamps_s`` ascending. Frames start at the first state and end at the last one.
    """
    if not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be positive and finite, got {fps}")
    if not len(stamps_s):
        return []
    t0, t1 = float(stamps_s[0]), float(stamps_s[-1])
    n = int(math.floor((t1 - t0) * fps + 1e-9)) + 1
    return [max(0, bisect.bisect_right(stamps_s, t0 + k / fps + 1e-9) - 1) for k in range(n)]


def _render_frames(job) -> list:
    """One worker's share of the frames: (states, width, height, config) -> GIF frames (PIL, palette mode)."""
    from PIL import Image

    from .pybullet_engine import PyBulletSim

    states, width, height, config = job
    engine = PyBulletSim(config)
    try:
        names = engine.joint_names
        out = []
        for pos, orn, q_by_name in states:
            engine.set_state(pos, orn, np.array([float(q_by_name.get(name, 0.0)) for name in names]))
            # each frame's own 256-colour palette by Pillow's fast octree (under 1 ms a frame, against
            # 10 ms for the median cut of convert("P", ADAPTIVE); a frame of the trot loses at most 8 of 255
            # in a channel, 0.02 on average)
            frame = Image.fromarray(engine.render_rgb(width, height))
            out.append(frame.quantize(256, method=Image.Quantize.FASTOCTREE))
        return out
    finally:
        engine.close()


def _render_in_processes(jobs) -> list:
    """Each job in its own ``python -m soft_quad_sim.replay`` process (pickles over its stdin and stdout).

    New interpreters, not forks: the caller may hold threads (a main job's middleware), and no
    assumption is made about its ``__main__``.
    """
    import pickle
    import subprocess
    import sys

    procs = []
    try:
        for job in jobs:
            p = subprocess.Popen([sys.executable, "-m", "soft_quad_sim.replay"], stdin=subprocess.PIPE,
                                 stdout=subprocess.PIPE)
            procs.append(p)
            p.stdin.write(pickle.dumps(job))
            p.stdin.close()
        out = []
        for p in procs:
            data = p.stdout.read()
            if p.wait() != 0:
                raise RuntimeError(f"frame renderer exited with {p.returncode}")
            out.append(pickle.loads(data))
        return out
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()


def render_gif(states: Iterable[tuple[Sequence[float], Sequence[float], dict[str, float]]], path,
               fps: float = DEFAULT_FPS, width: int = 320, height: int = 240, config=None,
               workers: int = 1) -> int:
    """Write the GIF of ``states`` (base position [m], base quaternion x, y, z, w, {joint name: angle [rad]})
    at ``fps`` frames per second to ``path``; returns the number of frames.

    Joints missing from a state keep 0 (straight). ``config``: the SimConfig of the model (default Table II).
    ``workers`` > 1: the frames are rendered by that many processes, each its own PyBullet model and a
    contiguous share of the states (about 12 ms per 320 x 240 frame on one core: TinyRenderer's
    robot over the engine's own ground plane, see PyBulletSim.render_rgb);
    the GIF is the same. Each frame lasts 1 / fps, rounded to the GIF's 10 ms.
    """
    width, height = check_render_size(width, height)
    if not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be positive and finite, got {fps}")
    states = [(tuple(pos), tuple(orn), dict(q)) for pos, orn, q in states]
    if not states:
        raise ValueError("no states to render")
    workers = max(1, min(int(workers), len(states)))
    bounds = [len(states) * k // workers for k in range(workers + 1)]
    jobs = [(states[a:b], width, height, config) for a, b in zip(bounds[:-1], bounds[1:])]
    if workers == 1:
        frames = _render_frames(jobs[0])
    else:
        frames = [f for part in _render_in_processes(jobs) for f in part]
    frames[0].save(str(Path(path)), format="GIF", save_all=True, append_images=frames[1:],
                   duration=gif_frame_ms(fps), loop=0)
    return len(frames)


def _worker_main() -> int:
    """``python -m soft_quad_sim.replay``: render the pickled job on stdin, the frames pickled to stdout."""
    import os
    import pickle
    import sys

    job = pickle.load(sys.stdin.buffer)
    out = os.fdopen(os.dup(1), "wb")           # the pickle's own descriptor: PyBullet prints to fd 1
    os.dup2(os.open(os.devnull, os.O_WRONLY), 1)
    out.write(pickle.dumps(_render_frames(job)))
    out.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(_worker_main())
