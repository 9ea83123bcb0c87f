"""Streaming, resumable result files (CSV or Parquet) keyed by a stable hash.

Every trial becomes one row, written as soon as it finishes.  A row's ``key``
is :func:`trial_key`: a SHA-256 of the canonical JSON of the gait parameters
*and* the trial settings (duration, stop-on-fall, settle time, simulator
config), so a resumed sweep skips exactly the trials already done with the
same settings, and rows made with other settings are never mistaken for them.

CSV (``*.csv``): one file, a header line, rows appended and flushed one by one.
A kill can leave at most a partial last line; on resume it is cut off.

Parquet (``*.parquet``): a *directory* of part files (``part-*.parquet``),
each written to a temporary name and renamed into place (atomic), every
``flush_every`` rows or ``flush_seconds`` s and at close.  A kill loses at most
the rows not yet flushed (they are re-run on resume).  Read it with
:func:`read_results` or ``pandas.read_parquet(dir)``.
"""
from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import time
import uuid
from collections.abc import Iterable
from pathlib import Path
from typing import Any

#: Bump when the meaning of a row changes; part of every key.
SCHEMA_VERSION = 2   # 2: 60 Hz trial samples; run measures, support quantities and gait class in each row

#: Parameter columns, in GaitParams order (+ k of eq. 20).
PARAM_COLUMNS = ["gait", "stride_radius_m", "duty_cycle", "x_d_m", "frequency_hz", "delta_t_s",
                 "turn_radius_m", "omega_d_rad", "k"]

#: Scalar TrialResult fields (contract of soft_quad_sim.trial.TrialResult).
METRIC_COLUMNS = ["outcome", "duration_s", "sim_time_s", "wall_time_s", "mean_speed_mps",
                  "speed_bl_per_s", "lateral_drift_m", "yaw_rate_radps",
                  "angular_speed_per_turn_radius", "roll_max_rad", "pitch_max_rad",
                  "min_body_height_m", "fell", "fell_time_s", "slip_m", "distance_m",
                  "energy_j", "cost_of_transport", "message"]

BASE_COLUMNS = ["key", "index", "settings_hash"]
TAIL_COLUMNS = ["extra_json", "eval_wall_s", "eval_cpu_s", "host", "pid", "finished_unix"]
COLUMNS = BASE_COLUMNS + PARAM_COLUMNS + METRIC_COLUMNS + TAIL_COLUMNS

NUMERIC = {c for c in PARAM_COLUMNS + METRIC_COLUMNS if c not in ("gait", "outcome", "message", "fell")}
NUMERIC |= {"index", "eval_wall_s", "eval_cpu_s", "pid", "finished_unix"}


class ResultFileError(RuntimeError):
    """A result file that cannot be resumed or read; the message says why."""


def _canon(v: Any):
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return v
    if isinstance(v, int):
        return float(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return float(f"{v:.12g}")
    if isinstance(v, dict):
        return {str(k): _canon(x) for k, x in sorted(v.items())}
    if isinstance(v, (list, tuple)):
        return [_canon(x) for x in v]
    try:  # numpy scalars
        return _canon(v.item())
    except AttributeError:
        return str(v)


def canonical_json(obj: Any) -> str:
    """JSON with sorted keys and floats rounded to 12 significant digits."""
    return json.dumps(_canon(obj), sort_keys=True, separators=(",", ":"))


def settings_hash(settings: dict) -> str:
    return hashlib.sha256(canonical_json(settings).encode()).hexdigest()[:16]


def trial_key(params: dict, settings: dict) -> str:
    """Stable key of one trial: same params + settings -> same key, across
    processes, machines and Python versions (no ``hash()``)."""
    doc = {"schema": SCHEMA_VERSION, "params": params, "settings": settings}
    return hashlib.sha256(canonical_json(doc).encode()).hexdigest()[:24]


def format_for(path) -> str:
    s = str(path).lower().rstrip("/")
    if s.endswith(".csv"):
        return "csv"
    if s.endswith(".parquet") or s.endswith(".pq"):
        return "parquet"
    raise ResultFileError(f"{path}: unknown result format (use a .csv or .parquet name)")


def normalise_row(row: dict) -> dict:
    """Row with exactly :data:`COLUMNS`; unknown keys go to ``extra_json``."""
    out = {c: row.get(c) for c in COLUMNS}
    extra = {k: v for k, v in row.items() if k not in out}
    if extra:
        prev = json.loads(out["extra_json"]) if out.get("extra_json") else {}
        prev.update(_canon(extra))
        out["extra_json"] = json.dumps(prev, sort_keys=True)
    for c in NUMERIC:
        v = out.get(c)
        if v is None or v == "":
            out[c] = None
            continue
        try:
            out[c] = float(v) if c not in ("index", "pid") else int(v)
        except (TypeError, ValueError):
            out[c] = None
    if out.get("fell") is not None and not isinstance(out["fell"], bool):
        out["fell"] = str(out["fell"]).strip().lower() in ("1", "true", "yes")
    return out


# --------------------------------------------------------------------------- CSV
class CsvWriter:
    def __init__(self, path: Path, fsync_seconds: float = 5.0):
        self.path = Path(path)
        self.fsync_seconds = fsync_seconds
        self._last_sync = time.monotonic()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        new = not self.path.exists() or self.path.stat().st_size == 0
        if not new:
            _repair_csv_tail(self.path)
            with open(self.path, newline="") as fh:
                header = next(csv.reader(fh), None)
            if header != COLUMNS:
                raise ResultFileError(
                    f"{self.path}: its columns differ from this version's ({len(header or [])} vs "
                    f"{len(COLUMNS)}); write to a new file")
        self._fh = open(self.path, "a", newline="")
        self._w = csv.DictWriter(self._fh, fieldnames=COLUMNS, extrasaction="ignore")
        if new:
            self._w.writeheader()
            self._fh.flush()

    def write(self, row: dict) -> None:
        r = normalise_row(row)
        self._w.writerow({k: ("" if v is None else _csv_value(v)) for k, v in r.items()})
        self._fh.flush()  # survives a kill of this process (page cache)
        if time.monotonic() - self._last_sync > self.fsync_seconds:
            os.fsync(self._fh.fileno())
            self._last_sync = time.monotonic()

    def close(self) -> None:
        if not self._fh.closed:
            self._fh.flush()
            os.fsync(self._fh.fileno())
            self._fh.close()


def _csv_value(v):
    if isinstance(v, float):
        return repr(v)
    return v


def _repair_csv_tail(path: Path) -> None:
    """Cut a partial last line left by a kill (no trailing newline)."""
    with open(path, "rb+") as fh:
        fh.seek(0, os.SEEK_END)
        size = fh.tell()
        if size == 0:
            return
        fh.seek(size - 1)
        if fh.read(1) == b"\n":
            return
        # find the last newline
        pos = size - 1
        block = 4096
        while pos > 0:
            start = max(0, pos - block)
            fh.seek(start)
            chunk = fh.read(pos - start)
            i = chunk.rfind(b"\n")
            if i >= 0:
                fh.truncate(start + i + 1)
                return
            pos = start
        fh.truncate(0)


def _read_csv_rows(path: Path) -> list[dict]:
    text = Path(path).read_bytes()
    if not text.endswith(b"\n"):
        text = text[: text.rfind(b"\n") + 1]
    rows = list(csv.DictReader(io.StringIO(text.decode("utf-8", errors="replace"), newline="")))
    return [normalise_row(r) for r in rows if r.get("key") and r.get("outcome")]


# --------------------------------------------------------------------------- Parquet
class ParquetWriter:
    def __init__(self, path: Path, flush_every: int = 200, flush_seconds: float = 20.0):
        self.path = Path(path)
        self.path.mkdir(parents=True, exist_ok=True)
        self.flush_every = max(1, int(flush_every))
        self.flush_seconds = flush_seconds
        self._buf: list[dict] = []
        self._last = time.monotonic()
        self._run = f"{int(time.time())}-{uuid.uuid4().hex[:8]}"
        self._seq = 0

    def write(self, row: dict) -> None:
        self._buf.append(normalise_row(row))
        if len(self._buf) >= self.flush_every or time.monotonic() - self._last > self.flush_seconds:
            self.flush()

    def flush(self) -> None:
        self._last = time.monotonic()
        if not self._buf:
            return
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pylist(self._buf, schema=arrow_schema())
        name = f"part-{self._run}-{self._seq:05d}.parquet"
        tmp = self.path / (name + ".tmp")
        pq.write_table(table, tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, self.path / name)
        self._seq += 1
        self._buf.clear()

    def close(self) -> None:
        self.flush()


def arrow_schema():
    import pyarrow as pa

    fields = []
    for c in COLUMNS:
        if c in ("index", "pid"):
            t = pa.int64()
        elif c == "fell":
            t = pa.bool_()
        elif c in NUMERIC:
            t = pa.float64()
        else:
            t = pa.string()
        fields.append(pa.field(c, t))
    return pa.schema(fields)


def _read_parquet_rows(path: Path) -> list[dict]:
    import pyarrow.parquet as pq

    rows = []
    for f in sorted(Path(path).glob("part-*.parquet")):
        try:
            rows.extend(pq.read_table(f).to_pylist())
        except Exception as e:  # a damaged part: say so, skip it (its trials re-run)
            print(f"warning: skipping unreadable result part {f}: {e}")
    return [normalise_row(r) for r in rows if r.get("key") and r.get("outcome")]


# --------------------------------------------------------------------------- API
def open_writer(path, **kw):
    fmt = format_for(path)
    if fmt == "csv":
        return CsvWriter(Path(path), **{k: v for k, v in kw.items() if k == "fsync_seconds"})
    return ParquetWriter(Path(path), **{k: v for k, v in kw.items() if k in ("flush_every", "flush_seconds")})


def read_rows(path) -> list[dict]:
    """All complete rows of a result file (CSV file or Parquet directory)."""
    p = Path(path)
    if not p.exists():
        return []
    fmt = format_for(p)
    if fmt == "csv":
        if p.is_dir():
            raise ResultFileError(f"{p} is a directory, expected a CSV file")
        return _read_csv_rows(p)
    if p.is_file():  # a single parquet file written by someone else
        import pyarrow.parquet as pq
        return [normalise_row(r) for r in pq.read_table(p).to_pylist()]
    return _read_parquet_rows(p)


def done_keys(path) -> set[str]:
    return {r["key"] for r in read_rows(path)}


def read_results(path):
    """Result rows as a pandas DataFrame, one row per key (the last one wins)."""
    import pandas as pd

    rows = read_rows(path)
    df = pd.DataFrame(rows, columns=COLUMNS)
    if len(df):
        df = df.drop_duplicates("key", keep="last").reset_index(drop=True)
    return df


def write_rows(path, rows: Iterable[dict]) -> None:
    w = open_writer(path)
    try:
        for r in rows:
            w.write(r)
    finally:
        w.close()
