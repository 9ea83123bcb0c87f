"""Dask workers as SLURM jobs (dask-jobqueue ``SLURMCluster``) for ``run --slurm``.

The sweep client (``soft_quad_sweep run ... --slurm``) runs the Dask scheduler
in its own process, on the login node or inside an sbatch job, and submits
``jobs`` batch jobs with ``sbatch``; each job starts one Dask worker process
per core (one thread each: a trial is CPU-bound Python + Bullet).  Results
travel back to the client, which alone writes the result file, so a trial is
recorded exactly once however many jobs die.

While the sweep runs, :class:`SlurmWorkers` polls ``squeue``: a job that left
the queue is replaced by a new one, and the trials that were running on it go
back to the other workers.  Jobs that reached their walltime are always
replaced; jobs that ended early (``scancel``, node failure, a crash) at most
``max_replacements`` times (default 2 x jobs), then the sweep stops.  When
the client itself stops (its allocation ends, Ctrl-C, SIGTERM) it cancels its
worker jobs; the same command run again resumes from the result file.
"""
from __future__ import annotations

import dataclasses
import importlib.util
import os
import re
import shlex
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

#: bytes of memory per job core when --slurm-memory is not given
DEFAULT_MEMORY_PER_CORE = 2 * 1024 ** 3
#: seconds between two squeue polls
POLL_S = 5.0
#: a job that ran this fraction of its walltime ended as planned (replaced without limit)
WALLTIME_DONE = 0.9
#: squeue states of a job that still runs or will run (anything else, or not listed: it ended)
LIVE_STATES = frozenset({"PENDING", "CONFIGURING", "RUNNING", "SUSPENDED", "REQUEUED", "REQUEUE_HOLD",
                         "REQUEUE_FED", "RESIZING", "SIGNALING", "STAGE_OUT", "RESV_DEL_HOLD"})


class SlurmError(ValueError):
    """Bad --slurm options or a SLURM command that failed."""


_WALLTIME = re.compile(r"^(?:(\d+)-)?(\d+)(?::(\d+))?(?::(\d+))?$")


def walltime_s(text: str) -> int:
    """SLURM's time formats -> seconds: M, M:S, H:M:S, D-H, D-H:M, D-H:M:S."""
    m = _WALLTIME.match(str(text).strip())
    if not m:
        raise SlurmError(f"--slurm-walltime {text!r}: use SLURM's format HH:MM:SS (or MM, MM:SS, "
                         f"D-HH, D-HH:MM, D-HH:MM:SS)")
    d, a, b, c = m.groups()
    if d is not None:    # D-H[:M[:S]]
        s = int(d) * 86400 + int(a) * 3600 + int(b or 0) * 60 + int(c or 0)
    elif c is not None:  # H:M:S
        s = int(a) * 3600 + int(b) * 60 + int(c)
    elif b is not None:  # M:S
        s = int(a) * 60 + int(b)
    else:                # M
        s = int(a) * 60
    if s <= 0:
        raise SlurmError(f"--slurm-walltime {text!r} must be longer than 0 s")
    return s


def memory_bytes(text: str) -> int:
    """``16GB``, ``2GiB``, ``500MB``, ``4G`` -> bytes (dask's parse_bytes)."""
    from dask.utils import parse_bytes

    t = str(text).strip()
    n = None
    if re.fullmatch(r"\d+(\.\d+)?\s*[A-Za-z]+", t):   # a unit is required: SLURM reads a bare 64 as MB
        try:
            n = parse_bytes(t)
        except (ValueError, TypeError, KeyError):
            n = None
    if n is None or n < 2 ** 20:
        raise SlurmError(f"--slurm-memory {text!r}: give the memory of one job (at least 1 MiB) "
                         f"with a unit, e.g. 16GB, 2GiB or 500MB")
    return int(n)


@dataclasses.dataclass
class SlurmOptions:
    """What ``run --slurm`` asks SLURM for (the CLI's ``--slurm-*`` options)."""

    partition: str | None = None   # None: the cluster's default partition
    jobs: int = 2                  # batch jobs kept running
    cores: int = 8                 # cores per job = Dask worker processes per job
    memory: str | None = None      # per job; None: 2 GiB per core
    walltime: str = "01:00:00"     # per job
    account: str | None = None
    #: shell lines run in each job before the worker starts; None: source the
    #: workspace this client runs from ($SOFT_QUAD_ROOT/scripts/env.sh)
    prologue: list | None = None
    log_dir: str | None = None     # worker job logs; None: <output>.slurm-logs next to the output
    interface: str | None = None   # network interface workers reach the scheduler on (e.g. ib0)
    max_replacements: int | None = None  # jobs that ended early replaced; None: 2 x jobs

    def validate(self) -> SlurmOptions:
        for name in ("jobs", "cores"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise SlurmError(f"--slurm-{name} {v!r} must be an integer >= 1")
        if self.partition is not None and not re.fullmatch(r"[A-Za-z0-9_.,+-]+", self.partition):
            raise SlurmError(f"--slurm-partition {self.partition!r} is not a partition name "
                             f"(`sinfo -s` lists them)")
        if self.account is not None and not re.fullmatch(r"[A-Za-z0-9_.+-]+", self.account):
            raise SlurmError(f"--slurm-account {self.account!r} is not an account name")
        walltime_s(self.walltime)
        if self.memory is not None:
            memory_bytes(self.memory)
        if self.max_replacements is not None and self.max_replacements < 0:
            raise SlurmError("max_replacements must be >= 0")
        return self

    def job_memory(self) -> str:
        """The memory of one job as dask-jobqueue takes it."""
        if self.memory is not None:
            return str(self.memory)
        return f"{self.cores * DEFAULT_MEMORY_PER_CORE // 1024 ** 2}MiB"

    def job_prologue(self) -> list:
        lines = ["export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1"]
        if self.prologue is not None:
            return lines + list(self.prologue)
        root = os.environ.get("SOFT_QUAD_ROOT")
        if root:
            lines.append(f"source {shlex.quote(str(Path(root) / 'scripts' / 'env.sh'))}")
        return lines

    def describe(self) -> str:
        mem = self.job_memory()
        return (f"{self.jobs} job(s) x {self.cores} core(s), {mem} each, walltime {self.walltime}, "
                f"partition {self.partition or '(the default)'}")


def require_sbatch():
    """A clear error where the SLURM client commands are missing."""
    missing = [c for c in ("sbatch", "squeue", "scancel") if shutil.which(c) is None]
    if missing:
        raise SlurmError(f"{', '.join(missing)} not found on PATH: --slurm submits its workers as "
                         f"SLURM jobs, so run it on a SLURM login node (or inside an sbatch job)")


def check_job_script(script: str):
    """``sbatch --test-only`` on a worker job script: SLURM's own check of the partition,
    account, cores, memory and walltime, before anything is submitted."""
    import tempfile

    with tempfile.NamedTemporaryFile("w", suffix=".sh", prefix="soft_quad_sweep-") as f:
        f.write(script)
        f.flush()
        try:
            p = subprocess.run(["sbatch", "--test-only", f.name], capture_output=True, text=True, timeout=60)
        except subprocess.TimeoutExpired:
            raise SlurmError("sbatch --test-only did not answer in 60 s: is slurmctld reachable "
                             "(`sinfo`)?") from None
    if p.returncode != 0:
        why = " ".join((p.stderr or p.stdout).split())
        raise SlurmError(f"SLURM refuses the worker jobs ({why}); check --slurm-partition, "
                         f"--slurm-account, --slurm-cores, --slurm-memory and --slurm-walltime "
                         f"against `sinfo -s` / `scontrol show partition`")


def default_log_dir(output) -> Path:
    out = Path(output)
    return out.parent / f"{out.name.split('.')[0] or 'sweep'}.slurm-logs"


def cluster_kwargs(opts: SlurmOptions, log_dir) -> dict:
    """dask-jobqueue SLURMCluster arguments: one worker process per core, one thread each."""
    # the dashboard needs bokeh (not a dependency); without it, none
    dashboard = ":8787" if importlib.util.find_spec("bokeh") is not None else None
    return dict(cores=opts.cores, processes=opts.cores, memory=opts.job_memory(), walltime=opts.walltime,
                queue=opts.partition, account=opts.account, interface=opts.interface,
                job_name="soft_quad_sweep", log_directory=str(log_dir),
                job_script_prologue=opts.job_prologue(), python=sys.executable,
                scheduler_options={"dashboard_address": dashboard})


class SlurmWorkers:
    """A SLURMCluster kept at ``opts.jobs`` jobs, with a client; use as a context manager.

    ``log`` receives one-line status messages (job submitted / ended / replaced,
    workers connected)."""

    def __init__(self, opts: SlurmOptions, output, log: Callable[[str], None] | None = None):
        self.opts = opts.validate()
        self.output = output
        self.log = log or (lambda s: print(s, file=sys.stderr, flush=True))
        self.cluster = None
        self.client = None
        self.submitted: list[str] = []   # every job id, in order
        self.ended: list[str] = []       # job ids that left the queue while the sweep ran
        self.replacements = 0
        self._active: dict[str, str] = {}   # cluster name -> job id of the jobs in use
        self._last_poll = 0.0
        self._last_status = None
        self._unsubmitted = 0
        self._running_since: dict[str, float] = {}   # job id -> when squeue first showed it running

    def __enter__(self):
        require_sbatch()
        from dask_jobqueue import SLURMCluster
        from distributed import Client

        log_dir = Path(self.opts.log_dir) if self.opts.log_dir else default_log_dir(self.output)
        log_dir.mkdir(parents=True, exist_ok=True)
        self.cluster = SLURMCluster(**cluster_kwargs(self.opts, log_dir))
        try:
            check_job_script(self.cluster.job_script())
            self.client = Client(self.cluster)
        except BaseException:
            self.cluster.close()
            raise
        self.log(f"slurm: scheduler {self.cluster.scheduler_address}; {self.opts.describe()}; "
                 f"worker logs in {log_dir}/")
        self.cluster.scale(jobs=self.opts.jobs)
        return self

    def __exit__(self, *exc):
        try:
            if self.cluster is not None:
                self._record(self._jobs())
            if self.client is not None:
                self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()     # scancels every job it submitted
                self.log(f"slurm: cancelled the worker jobs; jobs used: {' '.join(self.submitted) or 'none'}")
        return False

    # -- bookkeeping ---------------------------------------------------------------------------

    def _jobs(self) -> dict:
        """name -> job id of the jobs the cluster holds (submitted, not closed)."""
        return {name: getattr(job, "job_id", None) for name, job in dict(self.cluster.workers).items()}

    def _queued(self, ids) -> dict | None:
        """job id -> SLURM state of the ids still running or pending; None when squeue failed."""
        if not ids:
            return {}
        try:
            p = subprocess.run(["squeue", "-h", "-j", ",".join(ids), "-o", "%i %T"],
                               capture_output=True, text=True, timeout=30)
        except (OSError, subprocess.TimeoutExpired):
            return None
        if p.returncode != 0 and "Invalid job id" not in p.stderr:
            return None
        out = {}
        for line in p.stdout.splitlines():
            parts = line.split()
            if len(parts) == 2 and parts[1] in LIVE_STATES:
                out[parts[0]] = parts[1]
        return out

    def poll(self, force: bool = False) -> bool:
        """Every POLL_S: report new jobs, replace jobs that left the queue.

        False when jobs keep ending (more than ``max_replacements`` replaced):
        the sweep should stop and be rerun."""
        now = time.monotonic()
        if not force and now - self._last_poll < POLL_S:
            return True
        self._last_poll = now
        jobs = self._jobs()
        self._record(jobs)
        if any(jid is None for jid in jobs.values()):
            self._unsubmitted += 1
            if self._unsubmitted >= 3:
                self.log("slurm: sbatch failed to submit a worker job (its error is above); stopping: "
                         "rerun to resume")
                return False
        else:
            self._unsubmitted = 0
        queued = self._queued(list(self._active.values()))
        if queued is None:
            return True
        # gone: left the queue, or dropped by the cluster itself (its worker was lost)
        for jid, state in queued.items():
            if state == "RUNNING":
                self._running_since.setdefault(jid, now)
        # gone: left the queue, or dropped by the cluster itself (its worker was lost)
        gone = {name: jid for name, jid in self._active.items() if jid not in queued or name not in jobs}
        if gone:
            self.cluster.sync(self._forget, list(gone))
            for name, jid in gone.items():
                del self._active[name]
                self.ended.append(jid)
            # a job that ran (nearly) its whole walltime ended as planned: always replaced
            full = WALLTIME_DONE * walltime_s(self.opts.walltime)
            expired = [j for j in gone.values() if now - self._running_since.get(j, now) >= full]
            early = [j for j in gone.values() if j not in expired]
            if expired:
                self.log(f"slurm: job(s) {' '.join(expired)} reached their walltime; submitting "
                         f"{len(expired)} new job(s)")
            if early:
                limit = self.opts.max_replacements
                limit = 2 * self.opts.jobs if limit is None else limit
                ids = " ".join(early)
                if self.replacements + len(early) > limit:
                    self.log(f"slurm: job(s) {ids} left the queue and {self.replacements} jobs that ended "
                             f"early were replaced already (limit {limit}); stopping: see the worker "
                             f"logs, then rerun to resume")
                    return False
                self.replacements += len(early)
                self.log(f"slurm: job(s) {ids} left the queue before their walltime (scancel, node "
                         f"failure, a crash); their trials go to the other workers; submitting "
                         f"{len(early)} replacement(s) ({self.replacements} of at most {limit})")
            self.cluster.scale(jobs=self.opts.jobs)
        states = sorted(queued[j] for j in self._active.values() if j in queued)
        nworkers = len(self.client.scheduler_info().get("workers", {}))
        counts = ", ".join(f"{states.count(s)} {s.lower()}" for s in sorted(set(states)))
        status = f"{len(states)} jobs ({counts or 'none'}), {nworkers} workers connected"
        if status != self._last_status and (states or self.submitted):
            self._last_status = status
            self.log(f"slurm: {status}")
        return True

    def _record(self, jobs):
        for name, jid in jobs.items():
            if jid and name not in self._active and jid not in self.submitted:
                self._active[name] = jid
                self.submitted.append(jid)
                self.log(f"slurm: submitted job {jid}")

    async def _forget(self, names):
        """Drop ended jobs from the cluster (on its event loop); scale() then submits new ones."""
        for name in names:
            self.cluster.worker_spec.pop(name, None)
            job = self.cluster.workers.pop(name, None)
            if job is not None:
                try:
                    await job.close()
                except Exception:  # noqa: BLE001 - the job is gone already
                    pass
