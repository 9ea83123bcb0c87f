#!/usr/bin/env python3
"""Write docs/foxglove_layout.json, the Foxglove layout of a soft_quad run (live or a bag).

    python scripts/make_foxglove_layout.py [OUTPUT]     # default docs/foxglove_layout.json

The panels are built with foxglove-sdk's ``foxglove.layouts`` classes (their
configurations are Foxglove's own panel settings); the file is written in the
format Foxglove's "Import from file..." of the layout menu reads and "Export"
writes (``configById`` with ``<PanelType>!<id>`` keys, and a ``layout`` tree of
two-way splits with ``splitPercentage``). A 3D panel with the robot (URDF from ``/robot_description``, links
placed by ``/tf``, fixed frame ``odom``, following ``base_link``) beside plots
of the forward and lateral speed (``/odom`` twist, in base_link), the pneumatic
power and energy (``/energy``), the 15 PMA pressures (``/pma_pressures``), the
feet's contact states and normal forces (``/foot_contacts``). Field paths are
checked against the message definitions by tests/workspace/test_ws_foxglove_layout.py.
"""
from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import foxglove.layouts as fl

MODULES = ("FR", "FL", "BL", "BR", "B")
LIMBS = ("FR", "FL", "BL", "BR")
HEADER = "headerStamp"
#: the SDK's panel type names that the app's layout files spell differently
APP_PANEL_TYPES = {"ThreeDee": "3D"}      # plot against the messages' stamps (sim time in simulation)


def _plot(title: str, series, y_label: str) -> fl.PlotPanel:
    return fl.PlotPanel(title=title, config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=v, label=label, timestamp_method=HEADER) for v, label in series],
        show_legend=True, legend_display="top", y_axis_label=y_label, x_axis_val="timestamp"))


def build() -> fl.Layout:
    robot = fl.ThreeDeePanel(title="robot", config=fl.ThreeDeeConfig(
        fixed_frame="odom", follow_tf="base_link", follow_mode="follow-position",
        topics={"/robot_description": fl.BaseRendererUrdfTopicSettings(visible=True, control_mode="transforms")},
        camera_state=fl.ThreeDeeCameraState(distance=1.2, perspective=True, phi=60.0, theta_offset=45.0,
                                            target=[0.0, 0.0, 0.0], target_offset=[-0.16, 0.0, 0.0],
                                            target_orientation=[0.0, 0.0, 0.0, 1.0], fovy=45.0,
                                            near=0.01, far=100.0)))
    speed = _plot("speed (odom twist in base_link)", [("/odom.twist.twist.linear.x", "forward [m/s]"),
                                                      ("/odom.twist.twist.linear.y", "lateral [m/s]"),
                                                      ("/odom.twist.twist.angular.z", "yaw rate [rad/s]")], "m/s")
    power = _plot("pneumatic power (eq. 26)", [("/energy.power", "power [W]"),
                                                ("/energy.energy", "energy since reset [J]")], "W, J")
    pressures = _plot("PMA pressures (gauge)", [(f"/pma_pressures.pressure[{3 * j + i}]", f"{m} PMA {i + 1} [Pa]")
                                                for j, m in enumerate(MODULES) for i in range(3)], "Pa")
    contacts = fl.StateTransitionsPanel(title="foot contacts", config=fl.StateTransitionsConfig(paths=[
        fl.StateTransitionsSeries(value=f"/foot_contacts.in_contact[{j}]", label=m, timestamp_method=HEADER)
        for j, m in enumerate(LIMBS)], show_points=False))
    forces = _plot("foot normal forces", [(f"/foot_contacts.normal_force[{j}]", f"{m} [N]")
                                          for j, m in enumerate(LIMBS)], "N")
    right = fl.SplitContainer(direction="column", items=[
        fl.SplitItem(proportion=1.0, content=speed), fl.SplitItem(proportion=1.0, content=power),
        fl.SplitItem(proportion=1.2, content=pressures), fl.SplitItem(proportion=0.6, content=contacts),
        fl.SplitItem(proportion=1.0, content=forces)])
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=1.3, content=robot), fl.SplitItem(proportion=1.0, content=right)]))


def to_app_layout(layout: fl.Layout) -> dict:
    """The SDK layout tree -> Foxglove's exported-layout dict (configById + binary split tree)."""
    tree = json.loads(layout.to_json())["content"]
    config_by_id: dict = {}

    def node(n):
        if n.get("type") == "panel":
            kind = APP_PANEL_TYPES.get(n["panelType"], n["panelType"])
            slug = re.sub(r"[^a-z0-9]+", "_", (n.get("title") or "panel").lower()).strip("_")
            base = f"{kind}!{slug}"
            key, k = base, 1
            while key in config_by_id:
                k += 1
                key = f"{base}{k}"
            cfg = dict(n.get("config") or {})
            if n.get("title"):
                cfg["foxglovePanelTitle"] = n["title"]
            config_by_id[key] = cfg
            return key
        items = n["items"]
        if len(items) == 1:
            return node(items[0]["content"])
        total = sum(i["proportion"] for i in items)
        return {"first": node(items[0]["content"]),
                "second": node({"direction": n["direction"], "items": items[1:]}),
                "direction": n["direction"],
                "splitPercentage": round(100.0 * items[0]["proportion"] / total, 3)}
    root = node(tree)
    return {"configById": config_by_id, "globalVariables": {}, "userNodes": {},
            "playbackConfig": {"speed": 1.0}, "layout": root}


def layout_json() -> str:
    """The layout as indented JSON text (what docs/foxglove_layout.json holds)."""
    return json.dumps(to_app_layout(build()), indent=2, sort_keys=True) + "\n"


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0]) if argv else Path(__file__).resolve().parents[1] / "docs" / "foxglove_layout.json"
    out.write_text(layout_json(), encoding="utf-8")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
