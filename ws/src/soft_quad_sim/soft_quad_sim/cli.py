"""``soft_quad_sim``: the robot model without a simulator (ROS-free).

    soft_quad_sim urdf > robot.urdf                 # the URDF of SimConfig's defaults (Table II)
    soft_quad_sim urdf --config my_robot.yaml -o robot.urdf

The URDF is the one the sim node publishes on ``robot_description`` and
PyBullet loads (:func:`soft_quad_sim.model.build_urdf`): on the real robot it
gives RViz or Foxglove the same model (``python -m soft_quad_sim urdf`` works
the same way).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="soft_quad_sim", description="The soft quadruped's model, without a simulator.")
    sub = p.add_subparsers(dest="command", required=True)
    u = sub.add_parser("urdf", help="print the URDF built from a SimConfig (as the sim publishes it)")
    u.add_argument("--config", default="", help="SimConfig YAML (default: Table II defaults)")
    u.add_argument("-o", "--output", default="", help="write here instead of standard output")
    return p


def main(argv: list[str] | None = None) -> int:
    a = build_parser().parse_args(argv)
    from .config import SimConfig
    from .model import build_urdf
    try:
        cfg = SimConfig.from_yaml(a.config) if a.config else SimConfig()
        text = build_urdf(cfg)
    except Exception as e:  # noqa: BLE001 - a bad config file: one clear line
        print(f"soft_quad_sim: bad configuration: {e}", file=sys.stderr)
        return 2
    if a.output:
        Path(a.output).write_text(text + "\n", encoding="utf-8")
    else:
        sys.stdout.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
