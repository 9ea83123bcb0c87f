"""scripts/run.sh --foxglove serves the live graph: it prints the ws:// address, and a WebSocket
client there sees the graph's topics (robot model included) and receives /tf of the moving robot
as CDR that deserialises to 42 link transforms."""
import asyncio
import os
import re
import signal
import socket
import subprocess
import time
from pathlib import Path

import pytest

import foxws

REPO = Path(__file__).resolve().parents[2]
RUN = REPO / "scripts" / "run.sh"
GRAPH_TOPICS = {"/tf", "/robot_description", "/odom", "/joint_states", "/foot_contacts", "/limb_curves",
                "/pma_pressures", "/energy", "/clock", "/supply/pressure", "/supply/flow"}

pytestmark = pytest.mark.ros


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_run_sh_foxglove_serves_the_live_graph(ros_domain, tmp_path):
    import websockets
    from rclpy.serialization import deserialize_message
    from tf2_msgs.msg import TFMessage

    port = _free_port()
    p = subprocess.Popen(["bash", str(RUN), "--foxglove", "--foxglove-port", str(port), "--duration-s", "12",
                          "--no-video", "--out", str(tmp_path / "run")], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True, env=dict(os.environ), start_new_session=True)
    lines = []
    try:
        url = None
        end = time.monotonic() + 240
        while url is None and time.monotonic() < end:
            line = p.stdout.readline()
            if not line:
                break
            lines.append(line)
            m = re.search(r"Foxglove: open (ws://127\.0\.0\.1:\d+)", line)
            url = m.group(1) if m else None
        assert url == f"ws://127.0.0.1:{port}", "".join(lines)

        async def client():
            for _ in range(200):         # the bridge starts with the graph: retry until it listens
                try:
                    ws = await websockets.connect(url, subprotocols=["foxglove.sdk.v1"])
                    break
                except OSError:
                    await asyncio.sleep(0.2)
            async with ws:
                channels = await foxws.channels(ws, GRAPH_TOPICS, timeout=60)   # binary frames skipped
                assert channels["/tf"]["schemaName"] == "tf2_msgs/msg/TFMessage"
                await foxws.subscribe(ws, [(1, channels["/tf"]["id"])])
                xs = []
                for _t, raw in await foxws.messages(ws, 1, 20, timeout=60):
                    tf = deserialize_message(raw, TFMessage)
                    assert len(tf.transforms) == 42 and tf.transforms[0].child_frame_id == "base_link"
                    xs.append(tf.transforms[0].transform.translation.x)
                return xs
        xs = asyncio.run(asyncio.wait_for(client(), 200))
        assert xs[-1] != xs[0]          # the robot moves
        out = p.communicate(timeout=240)[0]          # the run ends by itself, the bridge with it
    finally:
        if p.poll() is None:
            # Ctrl-C first: the main job stops the graph's nodes, which run in sessions of their own
            # and would outlive a SIGKILL of run.sh's group
            os.killpg(p.pid, signal.SIGINT)
            try:
                p.wait(60)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(10)
    assert p.returncode == 0, "".join(lines) + out[-3000:]
    assert "foxglove_bridge" in (tmp_path / "run" / "graph.log").read_text()
