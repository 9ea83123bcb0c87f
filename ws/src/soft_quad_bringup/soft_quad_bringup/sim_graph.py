"""The soft_quad simulation graph, defined once (ROS-free, no ``launch`` needed).

``scripts/run.sh`` (:mod:`.main_job`) and the launch file
``launch/soft_quad_sim.launch.py`` both build their nodes with :func:`nodes`
from :data:`GRAPH` and :data:`ARGS`; tests/bringup/test_bringup_launch_file.py
checks this definition. Adding a node is one :class:`NodeDef` in
:data:`GRAPH`; adding a parameter is one entry in a NodeDef's ``params`` (a
fixed value) or ``args`` (set from a graph argument, which is then a launch
argument and a main-job setting too).

Each node gets, in this order (later wins, as in ``ros2 launch``): its
package's parameter file ``share/<package>/config/<name>.yaml``, then
``use_sim_time`` (every node except the sim, which publishes ``/clock``),
then ``params``, then the graph arguments that were set.
"""
from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from .graph import NodeSpec

#: limb_curves rate of the gait generator [Hz]; the sim's lockstep period is its inverse
CONTROL_RATE_HZ = 100.0
#: the gait generator sends each sample this long ahead of its stamp [s] (10 samples at 100 Hz): the
#: sim in lockstep then waits only when it has used them all up, and every consumer still applies
#: each sample at its stamp (sim README, "Lockstep")
HORIZON_S = 0.1
#: the sim publishes /clock every this much sim time [s] (and whenever it waits), with the state
#: messages of those steps in one burst before it: every node on sim time pays for each /clock message
#: and each wake-up, the generator needs no more than its horizon ahead (half of it here) and the
#: pneumatics node keeps its 100 Hz supply samples on their own grid (sim README, "Lockstep")
CLOCK_PERIOD_S = 0.05
#: energy_monitor publishes EnergyState every 1 / this of sample time [Hz]; the main job waits for the
#: message at the last such boundary of its duration before it stops the graph
ENERGY_RATE_HZ = 10.0
#: environment of every node: synchronous publication in Fast DDS (the data is sent in the
#: publishing thread, no hand-off to a background thread): measured on the 2-core machine, the
#: graph's CPU per simulated second is about 0.34 s with it and 0.5 s without; an explicit setting wins
ENV = {"RMW_FASTRTPS_PUBLICATION_MODE": "SYNCHRONOUS"}
#: Fast DDS XML profile of the graph (``share/soft_quad_bringup/config/fastdds.xml``): announcement and
#: heartbeat periods that let the nodes find each other and stop quickly (the file says why); the
#: variables that name it (Fast DDS 2, as in Jazzy, and Fast DDS 3). A user's own profile file wins.
FASTDDS_PROFILE = "fastdds.xml"
FASTDDS_PROFILE_VARS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


@dataclass(frozen=True)
class Arg:
    """One graph argument: a launch argument of the launch file, a setting of the main job.

    ``default`` None means "not set": the node's parameter file decides.
    """

    type: type
    default: object
    description: str


#: The graph's arguments (a launch argument each; the main job sets them from its options).
ARGS: dict[str, Arg] = {
    "gait": Arg(str, None, "gait_generator gait: trot | crawl | stand (default: its parameter file's)"),
    "frequency_hz": Arg(float, None, "limb actuation frequency f [Hz]"),
    "stride_radius_m": Arg(float, None, "stride radius rho [m] (inner limb when turning)"),
    "x_d_m": Arg(float, None, "x_d [m], distance to the trajectory origin (the crawl's posture: 0.07)"),
    "turn_radius_m": Arg(float, None, "turn radius lambda [m]: > 0 left, < 0 right, 0 straight"),
    "heel_offset_m": Arg(float, None, "d in eq. (24) [m]; 0.08 reproduces the paper's turns"),
    "omega_d_rad": Arg(float, None, "crawl phase shift omega_d [rad], in [0, pi]"),
    "engine": Arg(str, None, "sim physics engine: pybullet (the paper's) | mujoco (default: its parameter file's)"),
    "terrain": Arg(str, None, "sim ground: flat | slope:0.17 | clutter:0.02 | rough:0.01,seed=3 "
                   "(soft_quad_sim.terrain spec; default: its parameter file's, flat)"),
    "real_time_factor": Arg(float, 1.0, "sim s per wall s; 0 = as fast as possible"),
    "end_time_s": Arg(float, None, "sim: hold the simulation at this sim time [s] (the main job's duration; "
                      "'' = run on)"),
    "gui": Arg(bool, False, "the sim engine's GUI window (needs a display)"),
    "video": Arg(str, "", "write the sim's headless video here (.gif; .mp4 with imageio-ffmpeg); '' = none"),
    "record": Arg(bool, True, "record a bag of every topic"),
    "bag": Arg(str, "", "bag directory ('' = ./rosbag2_<time>)"),
    "metadata": Arg(list, None, "KEY=VALUE entries stored in the bag's custom data"),
    "foxglove": Arg(bool, False, "serve the live graph to Foxglove (foxglove_bridge, WebSocket)"),
    "foxglove_port": Arg(int, 8765, "TCP port of the Foxglove WebSocket server"),
    "foxglove_host": Arg(str, "127.0.0.1", "interface the Foxglove server listens on (0.0.0.0: all)"),
}


@dataclass(frozen=True)
class NodeDef:
    """One node of the graph.

    ``params``: fixed parameter values. ``args``: parameter name -> graph
    argument name, set when the argument is set. ``sim_time``: runs on
    ``/clock``. ``when``: a bool graph argument that must be true for the
    node to start. ``subscribes``: the topics of the graph's held starts that
    the node subscribes. ``waits_for``: the node holds its start until this
    topic has as many matched subscribers as there are started nodes that
    subscribe it (its ``wait_for_subscribers`` parameter): the sim holds t = 0
    for ``odom``'s, the gait generator its first ``limb_curves`` for theirs,
    the pneumatics its first supply samples for theirs, the energy monitor
    its first EnergyState messages for the recorder. ``state_waits_for``: the
    same for a second topic, as the node's ``wait_for_state_subscribers`` (the
    sim also holds t = 0 until ``joint_states``, ``foot_contacts`` and ``/tf``
    have the recorder: it subscribes each topic when its discovery poll finds
    the topic's publisher, and the three may be found a poll after odom). No subscriber then
    misses the start of the run (a graph several times faster than real time
    would lose its first seconds to discovery), so the bag and the energy
    integral hold the whole run.
    """

    name: str
    package: str
    executable: str
    params: dict = field(default_factory=dict)
    args: dict = field(default_factory=dict)
    remaps: dict = field(default_factory=dict)
    sim_time: bool = True
    when: str | None = None
    subscribes: tuple[str, ...] = ()
    waits_for: str | None = None
    state_waits_for: str | None = None


#: The nodes in start order; the runner stops the first (the recorder) after the
#: others have exited, so it closes the bag last and holds the energy monitor's final state.
GRAPH: tuple[NodeDef, ...] = (
    NodeDef("recorder", "soft_quad_analysis", "recorder", args={"output": "bag", "metadata": "metadata"},
            when="record", subscribes=("odom", "joint_states", "limb_curves", "supply/flow", "energy")),
    NodeDef("energy_monitor", "soft_quad_pneumatics", "energy_monitor", subscribes=("odom", "supply/flow"),
            waits_for="energy", params={"publish_rate_hz": ENERGY_RATE_HZ}),
    NodeDef("pneumatics", "soft_quad_pneumatics", "pneumatics", params={"backend": "sim"},
            subscribes=("limb_curves",), waits_for="supply/flow"),
    # lockstep: the sim applies limb_curves at their stamps and waits for the gait
    # generator, so the motion does not depend on the machine's load
    NodeDef("sim", "soft_quad_sim", "sim", sim_time=False, subscribes=("limb_curves",), waits_for="odom",
            state_waits_for="joint_states",
            params={"lockstep": True, "lockstep_period_s": 1.0 / CONTROL_RATE_HZ,
                    "clock_period_s": CLOCK_PERIOD_S, "state_with_clock": True},
            args={"engine": "engine", "terrain": "terrain", "real_time_factor": "real_time_factor", "gui": "gui",
                  "record_path": "video", "end_time_s": "end_time_s"}),
    # the gait generator subscribes odom too (its closed loop): counted, so the sim cannot start
    # before the recorder has subscribed
    NodeDef("gait_generator", "soft_quad_gait", "gait_generator", subscribes=("odom",), waits_for="limb_curves",
            params={"rate_hz": CONTROL_RATE_HZ, "horizon_s": HORIZON_S},
            args={p: p for p in ("gait", "frequency_hz", "stride_radius_m", "x_d_m", "turn_radius_m",
                                 "heel_offset_m", "omega_d_rad")}),
    # the live view: subscribes a topic only while a Foxglove client shows it
    NodeDef("foxglove_bridge", "soft_quad_analysis", "foxglove_bridge", when="foxglove",
            args={"port": "foxglove_port", "host": "foxglove_host"}),
)


def _bool(s: str) -> bool:
    t = s.strip().lower()
    if t in ("true", "1", "yes", "on"):
        return True
    if t in ("false", "0", "no", "off"):
        return False
    raise ValueError(f"not a bool: {s!r}")


def parse_value(name: str, text: str):
    """A graph argument from its launch-argument text ('' = not set for arguments without a default)."""
    a = ARGS[name]
    if text == "" and a.default is None:
        return None
    if a.type is bool:
        return _bool(text)
    if a.type is float:
        return float(text)
    if a.type is int:
        return int(text)
    if a.type is list:
        import yaml
        v = yaml.safe_load(text)
        if v is None:
            return None
        if not isinstance(v, list):
            raise ValueError(f"{name}: need a list such as [a=1, b=2], got {text!r}")
        return [str(x) for x in v]
    return text


def launch_default(name: str) -> str:
    """The launch-argument default text of graph argument ``name``."""
    d = ARGS[name].default
    if d is None:
        return ""
    if isinstance(d, bool):
        return "true" if d else "false"
    return str(d)


def resolve(values: dict | None = None) -> dict:
    """Every graph argument with its value: ``values`` over the defaults (unknown names raise)."""
    values = dict(values or {})
    unknown = sorted(set(values) - set(ARGS))
    if unknown:
        raise KeyError(f"unknown graph argument(s): {unknown}; known: {sorted(ARGS)}")
    out = {}
    for name, a in ARGS.items():
        v = values.get(name, a.default)
        if v is not None and a.type is float:
            v = float(v)
        elif v is not None and a.type is list:
            v = [str(x) for x in v]
        elif v is not None and not isinstance(v, a.type):
            raise TypeError(f"graph argument {name} must be {a.type.__name__}, got {v!r}")
        out[name] = v
    return out


def _share(package: str) -> Path:
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory(package))


def config_file(package: str, node: str, share: Callable[[str], Path] = _share) -> Path:
    """``share/<package>/config/<node>.yaml``, the node's parameter file."""
    return share(package) / "config" / f"{node}.yaml"


def graph_env(share: Callable[[str], Path] = _share, environ=None) -> dict[str, str]:
    """The environment the graph's nodes get on top of their parent's: :data:`ENV` and the Fast DDS
    profile (:data:`FASTDDS_PROFILE`), each only where ``environ`` (default ``os.environ``) does not
    set it already; the profile also not when either of its variables is set, or when the file is
    not installed."""
    environ = os.environ if environ is None else environ
    env = {k: v for k, v in ENV.items() if k not in environ}
    if not any(k in environ for k in FASTDDS_PROFILE_VARS):
        try:
            f = share("soft_quad_bringup") / "config" / FASTDDS_PROFILE
        except (LookupError, ValueError):     # not installed (ament_index raises PackageNotFoundError)
            f = None
        if f is not None and f.is_file():
            env.update(dict.fromkeys(FASTDDS_PROFILE_VARS, str(f)))
    return env


def nodes(values: dict | None = None, share: Callable[[str], Path] = _share) -> list[NodeSpec]:
    """The graph's nodes for these argument values, as runnable specs (start order).

    ``share(package)`` gives a package's share directory (default: the ament
    index, as ``ros2 launch`` and ``ros2 run`` find it).
    """
    v = resolve(values)
    started = [d for d in GRAPH if d.when is None or v[d.when]]
    env = graph_env(share)
    specs = []
    for d in started:
        params: dict = {}
        if d.sim_time:
            params["use_sim_time"] = True
        params.update(d.params)
        if d.waits_for:
            params["wait_for_subscribers"] = sum(1 for o in started if d.waits_for in o.subscribes)
        if d.state_waits_for:
            params["wait_for_state_subscribers"] = sum(1 for o in started if d.state_waits_for in o.subscribes)
        for pname, aname in d.args.items():
            if v[aname] is not None:
                params[pname] = v[aname]
        f = config_file(d.package, d.name, share)
        specs.append(NodeSpec(d.name, d.package, d.executable, param_files=[f] if f.is_file() else [],
                              params=params, remaps=dict(d.remaps), env=dict(env)))
    return specs
