"""One graph definition (soft_quad_bringup.sim_graph) for the launch file and the main job.

This machine has no `launch`, so the launch file runs here against a minimal stand-in
of the launch API (recording what it is given); scripts/run.sh is the tested way to
start the graph here. The shared definition itself is checked against what is
installed: executables, parameter files, and that every parameter the graph sets is a
parameter of its node."""
import ast
import importlib.util
import os
import subprocess
import sys
import types
from pathlib import Path

import pytest
import yaml

from soft_quad_bringup import main_job, sim_graph

REPO = Path(__file__).resolve().parents[2]
LAUNCH = REPO / "ws" / "src" / "soft_quad_bringup" / "launch" / "soft_quad_sim.launch.py"
INSTALL = REPO / "ws" / "install"
SRC = REPO / "ws" / "src"


def _share(package):
    return INSTALL / package / "share" / package


class _Rec:
    def __init__(self, *args, **kw):
        self.args, self.kw = args, kw


class _LaunchConfiguration:
    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return context[self.name]


@pytest.fixture
def launch_file(monkeypatch):
    """The launch file's module, imported against stand-ins of launch / launch_ros."""
    mods = {
        "launch": types.SimpleNamespace(LaunchDescription=lambda entities: list(entities)),
        "launch.actions": types.SimpleNamespace(DeclareLaunchArgument=_Rec, OpaqueFunction=_Rec),
        "launch.substitutions": types.SimpleNamespace(LaunchConfiguration=_LaunchConfiguration),
        "launch_ros": types.SimpleNamespace(),
        "launch_ros.actions": types.SimpleNamespace(Node=_Rec),
    }
    for k, v in mods.items():
        monkeypatch.setitem(sys.modules, k, v)
    spec = importlib.util.spec_from_file_location("soft_quad_sim_launch", LAUNCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _run_launch(mod, **overrides):
    entities = mod.generate_launch_description()
    decl = [e for e in entities if "default_value" in e.kw]
    context = {e.args[0]: e.kw["default_value"] for e in decl}
    context.update(overrides)
    opaque = [e for e in entities if "function" in e.kw]
    assert len(opaque) == 1
    return decl, opaque[0].kw["function"](context)


def test_launch_file_is_generated_from_the_shared_definition(launch_file):
    decl, nodes = _run_launch(launch_file)
    assert [e.args[0] for e in decl] == list(sim_graph.ARGS)
    assert all(e.kw["description"] for e in decl)
    want = sim_graph.nodes({})
    assert [n.kw["name"] for n in nodes] == [s.name for s in want]
    for n, s in zip(nodes, want, strict=True):
        assert (n.kw["package"], n.kw["executable"]) == (s.package, s.executable)
        assert n.kw["parameters"] == [str(f) for f in s.param_files] + [s.params]
    by = {n.kw["name"]: n.kw["parameters"][-1] for n in nodes}
    # recorder, energy_monitor and gait_generator (its closed loop) subscribe odom
    assert by["sim"]["wait_for_subscribers"] == 3 and by["sim"]["lockstep"] is True
    # sim, pneumatics and recorder subscribe limb_curves: the generator holds its first samples for
    # them; energy_monitor and recorder subscribe the supply samples: the pneumatics holds them
    assert by["gait_generator"]["wait_for_subscribers"] == 3 and by["pneumatics"]["wait_for_subscribers"] == 2
    assert "end_time_s" not in by["sim"]       # the launch file runs on unless end_time_s is given
    assert by["gait_generator"]["horizon_s"] > 0 and by["sim"]["clock_period_s"] > 0
    # arguments reach the parameters, typed; an unset argument leaves the parameter file's value
    decl, nodes = _run_launch(launch_file, gait="crawl", omega_d_rad="1.0", record="false", gui="true",
                              metadata="[a=1, b=2]")
    by = {n.kw["name"]: n.kw["parameters"][-1] for n in nodes}
    assert "recorder" not in by
    assert by["gait_generator"]["gait"] == "crawl" and by["gait_generator"]["omega_d_rad"] == 1.0
    assert "frequency_hz" not in by["gait_generator"]
    assert by["sim"]["gui"] is True and by["sim"]["wait_for_subscribers"] == 2     # no recorder
    assert by["gait_generator"]["wait_for_subscribers"] == 2 and by["pneumatics"]["wait_for_subscribers"] == 1


def test_launch_file_names_no_node_or_parameter_itself():
    tree = ast.parse(LAUNCH.read_text())
    strings = {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str)}
    for d in sim_graph.GRAPH:
        assert d.package not in strings and d.executable not in strings, d.name
        for p in list(d.params) + list(d.args):
            assert p not in strings, p


def test_main_job_uses_the_shared_definition(tmp_path):
    tree = ast.parse(Path(main_job.__file__).read_text())
    calls = {n.func.id for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)}
    assert "NodeSpec" not in calls
    args = main_job.parse_args(["--profile", "crawl", "--fast", "--no-video"])
    specs = main_job.build_graph(args, tmp_path)
    assert specs == sim_graph.nodes(main_job.graph_values(args, tmp_path))
    by = {s.name: s.params for s in specs}
    assert by["sim"]["real_time_factor"] == 0.0 and by["sim"]["record_path"] == ""
    assert by["sim"]["wait_for_subscribers"] == 3 and by["recorder"]["output"] == str(tmp_path / "bag")
    assert by["sim"]["end_time_s"] == args.duration_s      # the sim holds at the run's end
    assert by["gait_generator"]["gait"] == "crawl" and by["gait_generator"]["wait_for_subscribers"] == 3


def _node_parameters(d) -> set:
    """Parameter names of node d: its parameter file's, or use_sim_time."""
    f = SRC / d.package / "config" / f"{d.name}.yaml"
    assert f.is_file(), f"{f}: every node of the graph has a parameter file"
    return set(yaml.safe_load(f.read_text())[d.name]["ros__parameters"]) | {"use_sim_time"}


def test_shared_definition_names_real_executables_configs_and_parameters():
    names = [d.name for d in sim_graph.GRAPH]
    assert len(set(names)) == len(names)
    assert {"sim", "gait_generator", "pneumatics", "energy_monitor", "recorder"} <= set(names)
    used_args = set()
    for d in sim_graph.GRAPH:
        assert (INSTALL / d.package / "lib" / d.package / d.executable).is_file(), f"{d.package}/{d.executable}"
        cfg = sim_graph.config_file(d.package, d.name, _share)
        assert cfg.is_file() and d.name in yaml.safe_load(cfg.read_text()), cfg
        known = _node_parameters(d)
        set_here = set(d.params) | set(d.args) | ({"wait_for_subscribers"} if d.waits_for else set())
        assert not set_here - known, f"{d.name}: {set_here - known} are not parameters of the node"
        assert set(d.args.values()) <= set(sim_graph.ARGS), d.name
        used_args |= set(d.args.values()) | ({d.when} if d.when else set())
        if d.when:
            assert sim_graph.ARGS[d.when].type is bool
    assert used_args == set(sim_graph.ARGS), "every graph argument sets something"
    # each held start waits for a topic that started nodes subscribe, and each topic has one holder
    waits = [d.waits_for for d in sim_graph.GRAPH if d.waits_for]
    assert sorted(waits) == ["energy", "limb_curves", "odom", "supply/flow"]
    for t in waits:
        assert any(t in d.subscribes for d in sim_graph.GRAPH), t
    assert (INSTALL / "soft_quad_bringup" / "share" / "soft_quad_bringup" / "launch" / LAUNCH.name).exists()


def test_graph_arguments_are_checked():
    with pytest.raises(KeyError, match="unknown graph argument"):
        sim_graph.nodes({"gaitt": "trot"})
    with pytest.raises(TypeError):
        sim_graph.nodes({"gui": "yes"})
    with pytest.raises(ValueError):
        sim_graph.parse_value("record", "maybe")
    with pytest.raises(ValueError):
        sim_graph.parse_value("metadata", "a=1")
    assert sim_graph.parse_value("frequency_hz", "") is None
    assert sim_graph.parse_value("bag", "") == ""


def test_graph_env_names_the_installed_fastdds_profile_unless_the_user_set_one(tmp_path):
    profile = _share("soft_quad_bringup") / "config" / sim_graph.FASTDDS_PROFILE
    assert profile.is_file(), f"{profile}: installed with the package"
    env = sim_graph.graph_env(_share, environ={})
    assert env == {**sim_graph.ENV, **dict.fromkeys(sim_graph.FASTDDS_PROFILE_VARS, str(profile))}
    # every node gets it (here too, unless this shell names a profile of its own)
    if not any(v in os.environ for v in sim_graph.FASTDDS_PROFILE_VARS):
        for spec in sim_graph.nodes(share=_share):
            assert spec.env[sim_graph.FASTDDS_PROFILE_VARS[0]] == str(profile), spec.name
    # the user's own profile (either variable) and explicit settings win
    for var in sim_graph.FASTDDS_PROFILE_VARS:
        mine = {var: "/home/me/my_dds.xml", "RMW_FASTRTPS_PUBLICATION_MODE": "ASYNCHRONOUS"}
        assert sim_graph.graph_env(_share, environ=mine) == {}
    # not installed (a share folder without the file, or no package): no profile, no error
    assert sim_graph.graph_env(lambda pkg: tmp_path, environ={}) == sim_graph.ENV

    def missing(pkg):
        raise LookupError(pkg)
    assert sim_graph.graph_env(missing, environ={}) == sim_graph.ENV


def test_fastdds_profile_is_accepted_by_fast_dds(ros_domain):
    """Fast DDS reports a profile it cannot parse on stderr and goes on with its defaults: the
    installed one must parse (a node with a reliable publisher starts and stops with it)."""
    profile = _share("soft_quad_bringup") / "config" / sim_graph.FASTDDS_PROFILE
    code = ("import rclpy; from std_msgs.msg import String; rclpy.init(); n = rclpy.create_node('p');"
            " n.create_publisher(String, 't', 10); n.destroy_node(); rclpy.shutdown(); print('up')")
    env = {**os.environ, **dict.fromkeys(sim_graph.FASTDDS_PROFILE_VARS, str(profile))}
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and "up" in p.stdout, p.stderr
    assert "XMLPARSER" not in p.stderr and "Error" not in p.stderr, p.stderr
