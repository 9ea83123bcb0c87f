#!/usr/bin/env python3
"""Make the ROS 2 Jazzy PyPI wheels' baked-in build paths resolve, inside a venv.

The wheels were built under ``/opt/python/cp311-cp311`` (manylinux): their
exported CMake files (``share/*/cmake/*Export.cmake``) name that prefix's
Python include folder and numpy include folder, and the ament resource index
(``share/ament_index/resource_index/parent_prefix_path/*``) names the prefix
itself. CMake refuses to generate while those include paths do not exist.
This rewrites them, in the venv only, to this machine's Python include folder,
the venv's numpy include folder and the venv prefix.

Usage: fix_wheel_paths.py VENV
Idempotent: a second run finds nothing to rewrite.
"""
import re
import subprocess
import sys
from pathlib import Path


def main(venv: str) -> int:
    venv_p = Path(venv).resolve()
    py = venv_p / "bin" / "python"
    info = subprocess.run(
        [str(py), "-c",
         "import sysconfig, numpy; print(sysconfig.get_paths()['include']); print(numpy.get_include())"],
        check=True, capture_output=True, text=True).stdout.split()
    py_inc, np_inc = info[0], info[1]
    share = venv_p / "share"
    # /opt/python/cp3XX-cp3XX/include/python3.X and .../site-packages/numpy/_core/include
    rx_np = re.compile(r"/opt/python/cp3\d+-cp3\d+/lib/python3\.\d+/site-packages/numpy/(_core|core)/include")
    rx_py = re.compile(r"/opt/python/cp3\d+-cp3\d+/include/python3\.\d+")
    rx_prefix = re.compile(r"/opt/python/cp3\d+-cp3\d+")
    changed = 0
    for f in share.glob("*/cmake/*.cmake"):
        text = f.read_text()
        if "/opt/python/" not in text:
            continue
        new = rx_np.sub(np_inc, text)
        new = rx_py.sub(py_inc, new)
        new = rx_prefix.sub(str(venv_p), new)
        if new != text:
            f.write_text(new)
            changed += 1
    idx = share / "ament_index" / "resource_index" / "parent_prefix_path"
    if idx.is_dir():
        for f in idx.iterdir():
            text = f.read_text()
            if "/opt/python/" in text:
                f.write_text(rx_prefix.sub(str(venv_p), text))
                changed += 1
    print(f"[setup] rewrote build paths in {changed} files under {share}")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    sys.exit(main(sys.argv[1]))
