#!/usr/bin/env python3
"""Workspace packages that only stand in for a system package, and are present in a ROS prefix.

    scripts/ws_fallbacks.py WS_SRC PREFIX [PREFIX ...]

Prints (space-separated) the names of the packages under WS_SRC whose
package.xml exports ``<soft_quad_fallback>`` (e.g. ws/src/tf2_msgs, the
TFMessage interface for a ROS 2 from PyPI wheels without tf2_msgs) and that a
PREFIX already provides (``PREFIX/share/<name>/package.xml``, as ament
installs every package). scripts/setup.sh passes them to ``colcon build
--packages-skip``, so the real package of /opt/ros/jazzy is used and the
stand-in is not built. Standard library only.
"""
from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from pathlib import Path


def fallback_packages(ws_src: Path) -> list[str]:
    """Names of the workspace packages marked as stand-ins (``<export><soft_quad_fallback>``)."""
    out = []
    for xml in sorted(Path(ws_src).glob("*/package.xml")):
        root = ET.parse(xml).getroot()
        if root.find("export/soft_quad_fallback") is not None:
            out.append(root.findtext("name").strip())
    return out


def provided(name: str, prefixes) -> bool:
    """True if a prefix has the installed package ``name``."""
    return any((Path(p) / "share" / name / "package.xml").is_file() for p in prefixes if p)


def skipped(ws_src: Path, prefixes) -> list[str]:
    """The stand-in packages to skip: those a prefix provides."""
    return [n for n in fallback_packages(ws_src) if provided(n, prefixes)]


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    print(" ".join(skipped(Path(argv[0]), argv[1:])))
    return 0


if __name__ == "__main__":
    sys.exit(main())
