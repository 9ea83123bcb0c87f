"""One CSV file per topic (ROS-free).

Columns: ``log_time_ns`` (the bag's receive time), then every field of the
message flattened with dots (``pose.pose.position.x``); fixed and bounded
arrays of primitives are split into ``name.0``, ``name.1``, ...; sequences of
nested messages (e.g. DiagnosticArray.status) are written as one JSON cell.
File names are the topic name with ``/`` replaced by ``__`` (``/supply/flow``
-> ``supply__flow.csv``).
"""
from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from . import bagio


def _is_msg(v) -> bool:
    return hasattr(v, '__dataclass_fields__')


def _to_plain(v):
    if _is_msg(v):
        return {k: _to_plain(getattr(v, k)) for k in v.__dataclass_fields__}
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (list, tuple)):
        return [_to_plain(x) for x in v]
    if isinstance(v, (np.floating, np.integer, np.bool_)):
        return v.item()
    return v


def flatten(msg, prefix: str = '') -> dict:
    """Flat {column: value} of a decoded rosbags message."""
    out: dict = {}
    for name in msg.__dataclass_fields__:
        v = getattr(msg, name)
        key = f'{prefix}{name}'
        if _is_msg(v):
            out.update(flatten(v, key + '.'))
        elif isinstance(v, np.ndarray) and v.dtype != object:
            if v.dtype == np.uint8 and v.size > 64:
                out[key] = v.tobytes().hex()
            else:
                for i, x in enumerate(v.tolist()):
                    out[f'{key}.{i}'] = x
        elif isinstance(v, (list, tuple)):
            if v and not _is_msg(v[0]) and len(v) <= 64:
                for i, x in enumerate(v):
                    out[f'{key}.{i}'] = _to_plain(x)
            else:
                out[key] = json.dumps(_to_plain(list(v)))
        else:
            out[key] = _to_plain(v)
    return out


def topic_filename(topic: str) -> str:
    name = topic.strip('/').replace('/', '__') or 'root'
    return f'{name}.csv'


def export_bag(path, out_dir, topics: list[str] | None = None) -> dict[str, Path]:
    """Write one CSV per topic into ``out_dir``; returns {topic: csv path}."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    reader = bagio.open_reader(path)
    written: dict[str, Path] = {}
    try:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        if topics:
            missing = set(topics) - {c.topic for c in conns}
            if missing:
                raise bagio.BagError(f'topics not in the bag: {sorted(missing)}')
        rows: dict[str, list[dict]] = {c.topic: [] for c in conns}
        for conn, log_ns, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            row = {'log_time_ns': log_ns}
            row.update(flatten(msg))
            rows[conn.topic].append(row)
    finally:
        reader.close()
    for topic, rs in rows.items():
        p = out_dir / topic_filename(topic)
        cols: list[str] = []
        seen = set()
        for r in rs:
            for k in r:
                if k not in seen:
                    seen.add(k)
                    cols.append(k)
        with open(p, 'w', newline='') as fh:
            w = csv.DictWriter(fh, fieldnames=cols or ['log_time_ns'], extrasaction='ignore')
            w.writeheader()
            w.writerows(rs)
        written[topic] = p
    return written
