"""docs/foxglove_layout.json is what scripts/make_foxglove_layout.py writes, its split tree names
exactly its panels, and every plotted message path exists in the message types of the graph's
topics (so the plots are not silently empty in Foxglove)."""
import importlib
import json
import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
LAYOUT = REPO / "docs" / "foxglove_layout.json"
TOPIC_TYPES = {"/odom": "nav_msgs/msg/Odometry", "/energy": "soft_quad_msgs/msg/EnergyState",
               "/pma_pressures": "soft_quad_msgs/msg/PmaPressures", "/foot_contacts": "soft_quad_msgs/msg/FootContacts",
               "/robot_description": "std_msgs/msg/String", "/tf": "tf2_msgs/msg/TFMessage"}


def _cls(msgtype):
    pkg, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def _check_path(path: str) -> None:
    topic, _, fields = path.partition(".")
    assert topic in TOPIC_TYPES, path
    cls = _cls(TOPIC_TYPES[topic])
    for part in fields.split("."):
        m = re.fullmatch(r"([a-z_0-9]+)(?:\[(\d+)\])?", part)
        assert m, path
        types = cls.get_fields_and_field_types()
        assert m.group(1) in types, f"{path}: no field {m.group(1)} in {cls.__name__}"
        t = types[m.group(1)]
        if m.group(2) is not None:
            size = re.search(r"\[(\d+)\]$", t)
            assert size and int(m.group(2)) < int(size.group(1)), f"{path}: {t}"
            t = t.split("[")[0]
        if "/" in t:
            cls = _cls(t.replace("/", "/msg/", 1) if "/msg/" not in t else t)
        else:
            cls = None


def test_layout_is_generated_and_paths_exist(tmp_path):
    out = tmp_path / "layout.json"
    p = subprocess.run([sys.executable, str(REPO / "scripts" / "make_foxglove_layout.py"), str(out)],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert out.read_text() == LAYOUT.read_text(), "docs/foxglove_layout.json is stale: run the script"
    d = json.loads(LAYOUT.read_text())
    panels = d["configById"]

    def leaves(n):
        return [n] if isinstance(n, str) else leaves(n["first"]) + leaves(n["second"])
    assert sorted(leaves(d["layout"])) == sorted(panels)
    kinds = sorted(k.split("!")[0] for k in panels)
    assert kinds == ["3D", "Plot", "Plot", "Plot", "Plot", "StateTransitions"]
    three = panels["3D!robot"]
    assert three["topics"]["/robot_description"]["visible"] and three["followTf"] == "base_link"
    assert three["fixedFrame"] == "odom"
    paths = [s["value"] for k, c in panels.items() if not k.startswith("3D") for s in c["paths"]]
    for path in paths:
        _check_path(path)
    for want in ("/odom.twist.twist.linear.x", "/energy.power", "/pma_pressures.pressure[14]",
                 "/foot_contacts.in_contact[3]"):
        assert want in paths
