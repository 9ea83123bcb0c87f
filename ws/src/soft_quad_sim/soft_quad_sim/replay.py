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


def render_gif(states: Iterable[tuple[Sequence[float], Sequence[float], dict[str, float]]], path,
               fps: float = DEFAULT_FPS, width: int = 320, height: int = 240, config=None) -> int:
    """Write the GIF of ``states`` (base position [m], base quaternion x, y, z, w, {joint name: angle [rad]})
    at ``fps`` frames per second to ``path``; returns the number of frames.

    Joints missing from a state keep 0 (straight). ``config``: the SimConfig of the model (default Table II).
    """
    import imageio.v2 as imageio

    from .pybullet_engine import PyBulletSim

    width, height = check_render_size(width, height)
    path = Path(path)
    engine = PyBulletSim(config)
    n = 0
    try:
        names = engine.joint_names
        with imageio.get_writer(str(path), mode="I", duration=1.0 / fps, loop=0) as w:
            for pos, orn, q_by_name in states:
                q = np.array([float(q_by_name.get(name, 0.0)) for name in names])
                engine.set_state(pos, orn, q)
                w.append_data(engine.render_rgb(width, height))
                n += 1
    finally:
        engine.close()
    return n
