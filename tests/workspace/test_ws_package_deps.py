"""Every Python package's imports are declared in its package.xml, with a
rosdep key that exists (rosdistro's, or ours in ws/rosdep.yaml), so that
`rosdep install` and `colcon build` work on a full ROS 2 Jazzy machine."""
import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]
SRC = REPO / "ws" / "src"

# top-level Python module -> rosdep key(s) that provide it
MODULE_KEYS = {
    "numpy": {"python3-numpy"},
    "scipy": {"python3-scipy"},
    "yaml": {"python3-yaml"},
    "matplotlib": {"python3-matplotlib"},
    "mpl_toolkits": {"python3-matplotlib"},
    "pandas": {"python3-pandas"},
    "tqdm": {"python3-tqdm"},
    "pybullet": {"python3-pybullet-pip"},
    "pybullet_data": {"python3-pybullet-pip"},
    "mujoco": {"python3-mujoco-pip"},
    "rosbags": {"python3-rosbags-pip"},
    "mcap": {"python3-mcap-pip"},
    "mcap_ros2": {"python3-mcap-ros2-support-pip"},
    "nidaqmx": {"python3-nidaqmx-pip"},
    "dask": {"python3-dask-pip"},
    "distributed": {"python3-distributed-pip"},
    "dask_jobqueue": {"python3-dask-jobqueue-pip"},
    "optuna": {"python3-optuna-pip"},
    "pyarrow": {"python3-pyarrow-pip"},
    "imageio": {"python3-imageio-pip"},
    "PIL": {"python3-pillow-pip"},
    "hypothesis": {"python3-hypothesis-pip"},
    "foxglove": {"python3-foxglove-sdk-pip"},
    "websockets": {"python3-websockets-pip"},
    "yourdfpy": {"python3-yourdfpy-pip"},
    "pytest": {"python3-pytest"},
    "ament_index_python": {"ament_index_python"},
    "launch": {"launch"},
    "launch_ros": {"launch_ros"},
}
STDLIB = set(sys.stdlib_module_names)


def ros_packages():
    return sorted(p.parent for p in SRC.glob("*/package.xml"))


def python_packages():
    return [p for p in ros_packages() if (p / "setup.py").exists()]


def declared(pkg_dir: Path) -> set[str]:
    root = ET.parse(pkg_dir / "package.xml").getroot()
    tags = ("depend", "exec_depend", "build_depend", "test_depend", "buildtool_depend")
    return {e.text.strip() for t in tags for e in root.findall(t)}


def imports_of(pkg_dir: Path) -> dict[str, str]:
    """top-level module -> first file importing it (package code, not tests)."""
    found = {}
    for f in sorted(pkg_dir.rglob("*.py")):
        if "test" in f.relative_to(pkg_dir).parts[0:1] or f.name == "setup.py":
            continue
        tree = ast.parse(f.read_text(), str(f))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for n in names:
                found.setdefault(n.split(".")[0], str(f.relative_to(REPO)))
    return found


@pytest.mark.parametrize("pkg_dir", python_packages(), ids=lambda p: p.name)
def test_imports_declared(pkg_dir):
    ours = {p.name for p in ros_packages()}
    decl = declared(pkg_dir)
    missing = []
    for mod, where in imports_of(pkg_dir).items():
        if mod in STDLIB or mod == pkg_dir.name or mod == "setuptools":
            continue
        if mod in ours or mod.endswith(("_msgs", "_srvs", "_interfaces")) or mod in {"rclpy", "rosgraph_msgs"}:
            keys = {mod}
        elif mod in MODULE_KEYS:
            keys = MODULE_KEYS[mod]
        else:
            missing.append(f"{mod} (imported in {where}): no rosdep key known; "
                           "add it to MODULE_KEYS and ws/rosdep.yaml")
            continue
        if not keys & decl:
            missing.append(f"{mod} (imported in {where}): declare one of {sorted(keys)} in {pkg_dir.name}/package.xml")
    assert not missing, "\n".join(missing)


def test_pip_keys_defined_in_rosdep_yaml():
    keys = yaml.safe_load((REPO / "ws" / "rosdep.yaml").read_text())
    used = set()
    for p in ros_packages():
        used |= {k for k in declared(p) if k.endswith("-pip")}
    assert used <= set(keys), sorted(used - set(keys))


@pytest.mark.parametrize("pkg_dir", python_packages(), ids=lambda p: p.name)
def test_ament_python_layout(pkg_dir):
    """Console scripts land in lib/<pkg> (where `ros2 run` looks); resource marker present."""
    cfg = (pkg_dir / "setup.cfg").read_text()
    assert f"script_dir=$base/lib/{pkg_dir.name}" in cfg
    assert f"install_scripts=$base/lib/{pkg_dir.name}" in cfg
    assert (pkg_dir / "resource" / pkg_dir.name).exists()
    root = ET.parse(pkg_dir / "package.xml").getroot()
    assert root.find("export/build_type").text == "ament_python"
    assert root.find("name").text == pkg_dir.name
