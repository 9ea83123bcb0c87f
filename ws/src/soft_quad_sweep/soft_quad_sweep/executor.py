"""Run many trials: serial, a local process pool, a Dask cluster, or Dask workers as SLURM jobs.

All backends share one loop: keep at most ``max_in_flight`` trials submitted,
write each row to the result file the moment it comes back, update the progress
bar (tqdm: rate and ETA), and on resume skip every key already in the file.

Stopping: SIGINT/SIGTERM stop submitting, cancel what is queued, kill running
local workers and close the result file cleanly; a later run with the same
output resumes.  A SIGKILL loses at most the rows still in flight (CSV) or not
yet flushed (Parquet); they are simply run again.
"""
from __future__ import annotations

import collections
import dataclasses
import os
import queue
import re
import signal
import sys
import time
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

from .evaluate import evaluate_point, gait_params_fields, settings_for_key
from .storage import done_keys, open_writer, trial_key


@dataclasses.dataclass
class SweepSummary:
    total: int = 0            # points in the grid
    skipped: int = 0          # already in the result file (resume)
    ran: int = 0              # trials run now
    outcomes: dict = dataclasses.field(default_factory=dict)
    #: (outcome, reason) of the trials that were not ok, most common first, numbers as '#'
    reasons: list = dataclasses.field(default_factory=list)
    wall_s: float = 0.0
    interrupted: bool = False

    @property
    def trials_per_s(self) -> float:
        return self.ran / self.wall_s if self.wall_s > 0 else 0.0

    def text(self) -> str:
        oc = ", ".join(f"{k}={v}" for k, v in sorted(self.outcomes.items())) or "none"
        s = (f"{self.ran} trials run in {self.wall_s:.1f} s ({self.trials_per_s:.2f} trials/s); "
             f"{self.skipped} already done; grid {self.total}; outcomes: {oc}")
        if self.interrupted:
            s += " [interrupted: run again with the same output to resume]"
        if self.reasons:
            s += "\nmost common reasons trials were not ok:"
            for (outcome, why), n in self.reasons[:REASONS_SHOWN]:
                s += f"\n  {n} x {outcome}: {why or '(no message)'}"
            rest = sum(n for _, n in self.reasons[REASONS_SHOWN:])
            if rest:
                s += f"\n  ... {rest} more with other reasons (the message column of the results)"
        return s


#: reasons listed at the end of a sweep
REASONS_SHOWN = 5
_NUMBER = re.compile(r"[-+]?\d+(\.\d+)?(e[-+]?\d+)?")


def reason_of(row: dict) -> str:
    """A trial's failure reason with its numbers blanked, so that like reasons count together."""
    msg = str(row.get("message") or "").strip().splitlines()
    return _NUMBER.sub("#", msg[0])[:140] if msg else ""


def _worker_init():
    # workers leave Ctrl-C to the parent, which shuts the pool down cleanly
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # Bullet's C++ layer prints straight to fd 1 (its build banner at import,
    # b3Warning lines), which would garble the progress bar; results travel
    # through the pool's pipes, so a worker's stdout is sent to /dev/null unless SOFT_QUAD_SWEEP_WORKER_OUTPUT=1.
    if os.environ.get("SOFT_QUAD_SWEEP_WORKER_OUTPUT", "0") != "1":
        try:
            fd = os.open(os.devnull, os.O_WRONLY)
            os.dup2(fd, 1)
            os.close(fd)
        except OSError:
            pass


class _Stop:
    def __init__(self):
        self.flag = False
        self._old = {}

    def __enter__(self):
        for s in (signal.SIGINT, signal.SIGTERM):
            try:
                self._old[s] = signal.signal(s, self._handler)
            except ValueError:  # not the main thread
                pass
        return self

    def _handler(self, signum, frame):
        if self.flag:  # second signal: give up at once
            raise KeyboardInterrupt
        self.flag = True
        print(f"\nsignal {signum}: stopping after the running trials are cancelled; "
              f"rerun to resume", file=sys.stderr)

    def __exit__(self, *exc):
        for s, h in self._old.items():
            signal.signal(s, h)
        return False


def plan(points: Iterable[dict], settings: dict, output=None) -> tuple[list, int, int]:
    """(todo list of (index, key, point), total, skipped)."""
    ks = settings_for_key(settings)
    done = done_keys(output) if output is not None else set()
    todo, total, skipped = [], 0, 0
    seen = set()
    for i, p in enumerate(points):
        total += 1
        key = trial_key(gait_params_fields(p), ks)
        if key in done or key in seen:
            skipped += 1
            continue
        seen.add(key)
        todo.append((i, key, p))
    return todo, total, skipped


def run_sweep(points: Iterable[dict], settings: dict, output, backend: str = "process",
              workers: int | None = None, scheduler: str | None = None, progress: bool = True,
              max_in_flight: int | None = None, limit: int | None = None,
              on_row: Callable[[dict], None] | None = None, mp_context: str | None = None,
              writer_kwargs: dict | None = None, slurm=None) -> SweepSummary:
    """Evaluate ``points`` and stream rows to ``output`` (resuming it).

    backend: ``serial`` | ``process`` (default; ``workers`` processes, default
    all cores) | ``dask`` (``scheduler`` = ``tcp://host:port`` of a running
    cluster, or None for a LocalCluster of ``workers`` processes on 127.0.0.1) |
    ``slurm`` (Dask workers as SLURM batch jobs, ``slurm`` = a
    :class:`soft_quad_sweep.slurm.SlurmOptions`; jobs that end are replaced).
    ``limit``: run at most this many of the remaining trials (then stop).
    """
    t0 = time.monotonic()
    todo, total, skipped = plan(points, settings, output)
    if limit is not None:
        todo = todo[: max(0, int(limit))]
    summary = SweepSummary(total=total, skipped=skipped)
    workers = max(1, int(workers or os.cpu_count() or 1))
    max_in_flight = max_in_flight or 2 * workers
    writer = open_writer(output, **(writer_kwargs or {}))
    bar = _progress(total, skipped, progress)

    def log(msg):
        if bar is not None:
            bar.write(msg, file=sys.stderr)
        else:
            print(msg, file=sys.stderr, flush=True)
    outcomes = collections.Counter()
    reasons = collections.Counter()

    def handle(row):
        writer.write(row)
        outcomes[row.get("outcome", "?")] += 1
        if row.get("outcome") != "ok":
            reasons[(row.get("outcome", "?"), reason_of(row))] += 1
        summary.ran += 1
        if on_row:
            on_row(row)
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(" ".join(f"{k}:{v}" for k, v in sorted(outcomes.items())), refresh=False)

    try:
        with _Stop() as stop:
            if not todo:
                pass
            elif backend == "serial":
                for i, key, p in todo:
                    if stop.flag:
                        break
                    handle(evaluate_point(p, settings, i, key))
            elif backend == "process":
                _run_pool(todo, settings, workers, max_in_flight, handle, stop, mp_context)
            elif backend == "dask":
                _run_dask(todo, settings, workers, scheduler, max_in_flight, handle, stop)
            elif backend == "slurm":
                if slurm is None:
                    raise ValueError("backend 'slurm' needs slurm=SlurmOptions(...)")
                _run_dask(todo, settings, workers, None, max_in_flight, handle, stop,
                          slurm=slurm, output=output, log=log)
            else:
                raise ValueError(f"unknown backend {backend!r} (serial, process, dask, slurm)")
            summary.interrupted = stop.flag
    except KeyboardInterrupt:
        summary.interrupted = True
    finally:
        writer.close()
        if bar is not None:
            bar.close()
    summary.outcomes = dict(outcomes)
    summary.reasons = reasons.most_common()
    summary.wall_s = time.monotonic() - t0
    return summary


def _progress(total, initial, enabled):
    """A tqdm bar on a terminal; in a log file (batch jobs, pipes) a progress line every LOG_EVERY_S."""
    if not enabled:
        return None
    if not sys.stderr.isatty():
        return LineProgress(total, initial)
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="trial", dynamic_ncols=True, smoothing=0.05,
                file=sys.stderr, mininterval=0.5)


#: seconds between two progress lines of LineProgress
LOG_EVERY_S = 30.0


class LineProgress:
    """tqdm's update/set_postfix_str/write/close as plain lines for a log file:
    ``progress: 120/6125 trials (2.0 %), 0.45 trials/s, ETA 3h42m; ok:100 fell:20``."""

    def __init__(self, total, initial, every_s=None):
        self.total, self.n, self.initial = total, initial, initial
        self.every_s = LOG_EVERY_S if every_s is None else every_s
        self.t0 = self._last = time.monotonic()
        self.postfix = ""

    def update(self, k=1):
        self.n += k
        now = time.monotonic()
        if now - self._last >= self.every_s:
            self._last = now
            self._print(now)

    def set_postfix_str(self, s, refresh=True):
        self.postfix = s

    @staticmethod
    def write(msg, file=None):
        print(msg, file=file or sys.stderr, flush=True)

    def close(self):
        self._print(time.monotonic())

    def _print(self, now):
        ran, dt = self.n - self.initial, now - self.t0
        rate = ran / dt if dt > 0 else 0.0
        left = self.total - self.n
        eta = f", ETA {_hms(left / rate)}" if rate > 0 and left > 0 else ""
        pct = 100.0 * self.n / self.total if self.total else 100.0
        tail = f"; {self.postfix}" if self.postfix else ""
        print(f"progress: {self.n}/{self.total} trials ({pct:.1f} %), {rate:.2f} trials/s{eta}{tail}",
              file=sys.stderr, flush=True)


def _hms(s):
    s = int(round(s))
    h, m = divmod(s // 60, 60)
    return f"{h}h{m:02d}m" if h else f"{m}m{s % 60:02d}s"


def _run_pool(todo, settings, workers, max_in_flight, handle, stop, mp_context, max_retries=2):
    """Local process pool.

    A worker that dies (e.g. a crash inside Bullet) breaks the whole pool and
    fails every trial in flight.  The pool is then rebuilt and those trials
    become *suspects*, re-run one at a time (nothing else in flight), so the
    culprit is the one that breaks the pool alone; it is retried at most
    ``max_retries`` times, then recorded with outcome ``error``.  Innocent
    trials are not charged."""
    import multiprocessing as mp
    from concurrent.futures.process import BrokenProcessPool

    ctx = mp.get_context(mp_context or "forkserver")
    # one trial = one core: keep BLAS/OpenMP pools in the workers single-threaded
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")

    def new_pool():
        return ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init)

    pool = new_pool()
    queue = collections.deque(todo)
    suspects = collections.deque()
    retries = collections.Counter()
    pending = {}   # future -> (item, alone)
    try:
        def fill():
            while not stop.flag:
                if suspects:
                    if pending:
                        return
                    item, alone = suspects.popleft(), True
                elif queue and len(pending) < max_in_flight:
                    item, alone = queue.popleft(), False
                else:
                    return
                i, key, p = item
                pending[pool.submit(evaluate_point, p, settings, i, key)] = (item, alone)
                if alone:
                    return

        fill()
        while pending and not stop.flag:
            done, _ = wait(list(pending), timeout=0.5, return_when=FIRST_COMPLETED)
            broken = False
            for fut in done:
                item, alone = pending.pop(fut)
                i, key, p = item
                try:
                    row = fut.result()
                except BrokenProcessPool:
                    broken = True
                    if not alone:
                        suspects.append(item)
                        continue
                    retries[key] += 1
                    if retries[key] > max_retries:
                        handle(dict(p, index=i, key=key, outcome="error",
                                    message="worker process died running this trial "
                                            f"({max_retries + 1} times, alone)"))
                    else:
                        suspects.appendleft(item)
                    continue
                except Exception as e:
                    row = dict(p, index=i, key=key, outcome="error",
                               message=f"worker failed: {type(e).__name__}: {e}")
                handle(row)
            if broken:
                for item, _alone in pending.values():
                    suspects.append(item)
                pending.clear()
                pool.shutdown(wait=False, cancel_futures=True)
                pool = new_pool()
            fill()
    finally:
        if stop.flag or pending:
            for f in pending:
                f.cancel()
            procs = list((getattr(pool, "_processes", None) or {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            for pr in procs:  # running trials are re-run on resume
                if pr.is_alive():
                    pr.terminate()
        else:
            pool.shutdown(wait=True)


def _run_dask(todo, settings, workers, scheduler, max_in_flight, handle, stop,
              slurm=None, output=None, log=None):
    """Dask: a LocalCluster, the cluster at ``scheduler``, or (``slurm``) workers as SLURM jobs.

    The loop wakes every 0.5 s even when no trial finishes, so a stop signal
    is honoured at once and the SLURM jobs are looked after."""
    import contextlib

    from distributed import Client, LocalCluster

    with contextlib.ExitStack() as stack:
        keeper = None
        if slurm is not None:
            from .slurm import SlurmWorkers
            keeper = stack.enter_context(SlurmWorkers(slurm, output, log=log))
            client = keeper.client
            nworkers = slurm.jobs * slurm.cores
        else:
            if scheduler:
                client = Client(scheduler, timeout="30s")
            else:
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       host="127.0.0.1", dashboard_address=None)
                stack.callback(cluster.close)
                client = Client(cluster)
            stack.callback(client.close)
            nworkers = len(client.scheduler_info().get("workers", {}))
        max_in_flight = max(max_in_flight, 2 * max(1, nworkers))
        it = iter(todo)
        meta = {}   # future key -> (index, key, point)
        live = {}   # future key -> future, submitted and not yet handled
        finished = queue.Queue()   # futures, put there by dask's done callbacks

        def submit_one():
            nxt = next(it, None)
            if nxt is None:
                return False
            i, key, p = nxt
            fut = client.submit(evaluate_point, p, settings, i, key, pure=False,
                                key=f"soft_quad_trial-{key}-{time.monotonic_ns()}")
            meta[fut.key] = nxt
            live[fut.key] = fut
            fut.add_done_callback(finished.put)
            return True

        for _ in range(max_in_flight):
            if not submit_one():
                break
        while live and not stop.flag:
            done = []
            try:
                done.append(finished.get(timeout=0.5))
                while True:
                    done.append(finished.get_nowait())
            except queue.Empty:
                pass
            for fut in done:
                if fut.key not in live:
                    continue
                i, key, p = meta.pop(fut.key)
                live.pop(fut.key)
                try:
                    row = fut.result()
                except Exception as e:
                    row = dict(p, index=i, key=key, outcome="error",
                               message=f"dask task failed: {type(e).__name__}: {e}")
                handle(row)
                fut.release()
                if not stop.flag:
                    submit_one()
            if keeper is not None and not stop.flag and live and not keeper.poll():
                stop.flag = True   # SLURM jobs keep ending: stop; a rerun resumes
        if live:
            client.cancel(list(live.values()))
