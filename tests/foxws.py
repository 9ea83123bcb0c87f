"""A minimal Foxglove WebSocket client for the tests (over the `websockets` package).

foxglove-sdk 0.30.3's server sends a channel's advertise before it enters the channel in the
client's table (``ConnectedClient::advertise_channels``), so a subscribe sent the instant the
advertise arrives can be refused with the status "Unknown channel ID: N". The client does what a
client can: it sends that subscription again (``subscribe`` records them, ``recv`` retries, and
``RETRIES`` lists every retry)."""
import asyncio
import json
import re
import struct
import time

SUBS: dict = {}         # (connection, channel id) -> its subscription (to send again, see the docstring)
RETRIES: list = []      # (channel id, status message) of every subscription sent again


async def subscribe(ws, subs):
    """Subscribe to [(subscription id, channel id)] and remember them."""
    for sid, cid in subs:
        SUBS[(id(ws), cid)] = {"id": sid, "channelId": cid}
    await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": s, "channelId": c} for s, c in subs]}))


async def recv(ws, end, what):
    """The next message before monotonic time ``end``; refused subscriptions of the advertise race are sent again."""
    while True:
        try:
            m = await asyncio.wait_for(ws.recv(), max(0.01, end - time.monotonic()))
        except TimeoutError:
            raise AssertionError(f"{what} not received from the bridge in time") from None
        if isinstance(m, str):
            j = json.loads(m)
            hit = re.fullmatch(r"Unknown channel ID: (\d+)", j.get("message", "")) if j.get("op") == "status" else None
            if hit and (id(ws), int(hit.group(1))) in SUBS:
                RETRIES.append((int(hit.group(1)), j["message"]))
                await asyncio.sleep(0.05)
                await ws.send(json.dumps({"op": "subscribe", "subscriptions": [SUBS[(id(ws), int(hit.group(1)))]]}))
                continue
        return m


async def recv_json(ws, op, timeout=10.0):
    """The next text message with this op (binary and other ops are skipped)."""
    end = time.monotonic() + timeout
    while True:
        m = await recv(ws, end, f"an {op!r} message within {timeout:.1f} s")
        if isinstance(m, str):
            j = json.loads(m)
            if j.get("op") == op:
                return j


async def channels(ws, topics, timeout=20.0):
    """topic -> advertised channel, until every one of ``topics`` is advertised."""
    got = {}
    end = time.monotonic() + timeout
    while not set(topics) <= set(got):
        adv = await recv_json(ws, "advertise", timeout=end - time.monotonic())
        for c in adv["channels"]:
            got[c["topic"]] = c
    return got


PENDING: dict = {}      # (connection, subscription id) -> messages received while waiting for another one


async def messages(ws, sub_id, n, timeout=20.0):
    """n binary messageData payloads of subscription sub_id: (log_time_ns, cdr bytes)."""
    end = time.monotonic() + timeout
    while len(PENDING.get((id(ws), sub_id), [])) < n:
        have = {k[1]: len(v) for k, v in PENDING.items() if k[0] == id(ws)}
        m = await recv(ws, end, f"{n} messages of subscription {sub_id} within {timeout:.1f} s "
                                 f"(received per subscription so far: {have})")
        if isinstance(m, bytes) and m[0] == 0x01:
            sid, log_ns = struct.unpack_from("<IQ", m, 1)
            PENDING.setdefault((id(ws), sid), []).append((log_ns, m[13:]))
    got = PENDING[(id(ws), sub_id)]
    out, got[:] = got[:n], got[n:]
    return out
