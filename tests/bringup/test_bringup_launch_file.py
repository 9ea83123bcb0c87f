"""The launch file for full ROS installs names executables, parameter files and
parameters that exist. (This machine has no `launch`, so the file is checked
statically; scripts/run.sh is the tested way to start the graph here.)"""
import ast
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[2]
LAUNCH = REPO / "ws" / "src" / "soft_quad_bringup" / "launch" / "soft_quad_sim.launch.py"
INSTALL = REPO / "ws" / "install"


def _calls(tree, name):
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", None) == name]


def _kw(call, key):
    for k in call.keywords:
        if k.arg == key:
            return k.value
    return None


def test_launch_file_names_real_executables_and_configs():
    tree = ast.parse(LAUNCH.read_text())
    nodes = _calls(tree, "Node")
    assert len(nodes) == 5
    found = set()
    for n in nodes:
        pkg, exe, name = (_kw(n, k).value for k in ("package", "executable", "name"))
        assert (INSTALL / pkg / "lib" / pkg / exe).is_file(), f"{pkg}/{exe} is not installed"
        found.add(name)
        for c in _calls(n, "_config"):
            cpkg, cnode = (a.value for a in c.args)
            f = INSTALL / cpkg / "share" / cpkg / "config" / f"{cnode}.yaml"
            assert f.is_file(), f
            assert cnode in yaml.safe_load(f.read_text()), f"{f} has no section for node {cnode}"
    assert found == {"sim", "gait_generator", "pneumatics", "energy_monitor", "recorder"}
    assert (INSTALL / "soft_quad_bringup" / "share" / "soft_quad_bringup" / "launch" / LAUNCH.name).exists()


def test_launch_overrides_are_declared_parameters():
    tree = ast.parse(LAUNCH.read_text())
    params = {}
    for n in _calls(tree, "Node"):
        name = _kw(n, "name").value
        for d in ast.walk(_kw(n, "parameters")):
            if isinstance(d, ast.Dict):
                params.setdefault(name, set()).update(k.value for k in d.keys)
    gait_yaml = yaml.safe_load((REPO / "ws/src/soft_quad_gait/config/gait_generator.yaml").read_text())
    sim_yaml = yaml.safe_load((REPO / "ws/src/soft_quad_sim/config/sim.yaml").read_text())
    rec_yaml = yaml.safe_load((REPO / "ws/src/soft_quad_analysis/config/recorder.yaml").read_text())
    pn_yaml = yaml.safe_load((REPO / "ws/src/soft_quad_pneumatics/config/pneumatics.yaml").read_text())
    known = {"gait_generator": gait_yaml["gait_generator"]["ros__parameters"],
             "sim": sim_yaml["sim"]["ros__parameters"],
             "recorder": rec_yaml["recorder"]["ros__parameters"],
             "pneumatics": pn_yaml["pneumatics"]["ros__parameters"], "energy_monitor": {}}
    for node, keys in params.items():
        unknown = keys - set(known[node]) - {"use_sim_time"}
        assert not unknown, f"{node}: {unknown} are not parameters of the node"
