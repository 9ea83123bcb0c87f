"""Sweeps on a real SLURM cluster: a single-node SLURM that the test starts itself.

The ``slurm`` fixture starts munged (with a key generated for the test),
slurmctld and slurmd: one node with this machine's CPUs (at least 2: the
client's job and a worker job) and memory (as ``slurmd -C`` reports them),
one partition, localhost only, free ports,
proctrack/linuxproc, task/none, no cgroups, no accounting database (the job
completion log is a text file); everything lives in a temporary directory.
It waits until ``sinfo`` shows the node idle.

The test then runs the sweep README's "On a SLURM cluster" commands as they
are written there (each block's ``source scripts/env.sh`` in the checkout,
the other lines in a scratch directory):

1. the login-node smoke line (``soft_quad_sweep run ... --slurm ...``); once
   the first trial is recorded, one worker job is scancelled;
2. the README's ``sweep.sbatch`` and its smoke ``sbatch`` line; after the
   first trials the client's own job is scancelled (its allocation ends),
   then the same ``sbatch`` line again resumes.

Every trial must be recorded exactly once, with the outcome and metrics of
a local run of the same grid (trials are deterministic), and every job the
sweep submitted must be in SLURM's job completion log. The main README's
cluster blocks must equal the sweep README's. Teardown cancels every job,
stops the daemons and kills whatever still runs with this cluster's
SLURM_CONF in its environment, also when the test fails.

Without SLURM the test skips, with the install command in the reason;
``.ci/run`` installs it.
"""
import math
import os
import re
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from sweep_helpers import REPO, env  # noqa: E402

pytest.importorskip("soft_quad_sim.trial", reason="simulator trial API not available")
pytest.importorskip("dask_jobqueue", reason="dask-jobqueue not installed (requirements.lock)")

from soft_quad_sweep.storage import METRIC_COLUMNS, read_results  # noqa: E402

INSTALL = "sudo apt-get install -y slurm-wlm munge"
_SBIN = "/usr/sbin:/sbin:/usr/local/sbin"


def _which(name):
    return shutil.which(name) or shutil.which(name, path=_SBIN)


TOOLS = {n: _which(n) for n in ("munged", "slurmctld", "slurmd", "sbatch", "squeue", "scancel", "sinfo")}
_MISSING = [n for n, p in TOOLS.items() if p is None]

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(bool(_MISSING), reason=f"SLURM is not installed ({', '.join(_MISSING)} not found): "
                                              f"{INSTALL}"),
    pytest.mark.skipif(os.geteuid() != 0, reason="slurmd runs jobs as root here: run the test as root "
                                                 "(CI does)"),
]

SWEEP_README = REPO / "ws" / "src" / "soft_quad_sweep" / "README.md"
MAIN_README = REPO / "README.md"
MARK_COMMANDS = "<!-- slurm-commands"
MARK_SCRIPT = "<!-- slurm-sbatch-script"
MARK_SBATCH = "<!-- slurm-sbatch-commands"
#: the metrics of a trial (its wall time aside) that a SLURM run must reproduce exactly
SAME = [c for c in METRIC_COLUMNS if c != "wall_time_s"]
GRID_POINTS = 8


def _block(text, marker):
    """The ```bash block right after ``marker``."""
    i = text.index(marker)
    m = re.compile(r"```bash\n(.*?)```", re.S).search(text, i)
    assert m, f"no bash block after {marker}"
    return m.group(1)


def _readme_blocks(path):
    t = path.read_text()
    return {m: _block(t, m) for m in (MARK_COMMANDS, MARK_SCRIPT, MARK_SBATCH)}


def _free_ports(n):
    socks = []
    try:
        for _ in range(n):
            s = socket.socket()
            s.bind(("", 0))
            socks.append(s)
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


def _hardware():
    """slurmd -C's node line as a dict (CPUs, Boards, SocketsPerBoard, ..., RealMemory)."""
    out = subprocess.run([TOOLS["slurmd"], "-C"], capture_output=True, text=True, timeout=30).stdout
    first = out.splitlines()[0]
    return dict(kv.split("=", 1) for kv in first.split() if "=" in kv)


class SlurmCluster:
    """munged + slurmctld + slurmd on localhost, all state in ``self.root``."""

    def __init__(self, keep: Path):
        self.keep = keep                      # pytest's tmp_path: the logs are copied there
        # munged wants every directory above its socket searchable by all: not pytest's 0700 tmp
        self.root = Path(tempfile.mkdtemp(prefix="sqslurm-"))
        self.root.chmod(0o755)
        self.conf = self.root / "slurm.conf"
        self.log = self.root / "log"
        self.procs = {}
        self.env = env()
        self.env["SLURM_CONF"] = str(self.conf)
        self.env["PATH"] = self.env.get("PATH", "") + ":" + _SBIN

    # -- start ---------------------------------------------------------------------------------
    def start(self):
        r = self.root
        for d in ("log", "state", "spool", "munge"):
            (r / d).mkdir()
        (r / "munge").chmod(0o700)
        key = r / "munge" / "munge.key"
        key.write_bytes(os.urandom(1024))
        key.chmod(0o400)
        sock = r / "munge.sock"
        self._spawn("munged", [TOOLS["munged"], "-F", "--force", f"--socket={sock}", f"--key-file={key}",
                               f"--log-file={self.log / 'munged.log'}", f"--pid-file={r / 'munged.pid'}",
                               f"--seed-file={r / 'munge' / 'seed'}"])
        self._wait(lambda: sock.exists(), 20, "munged's socket")
        hw = _hardware()
        ctld_port, d_port = _free_ports(2)
        host = socket.gethostname().split(".")[0]
        if int(hw["CPUs"]) >= 2:
            node = ("NodeName=sqnode NodeAddr=127.0.0.1 NodeHostname={h} CPUs={CPUs} Boards={Boards} "
                    "SocketsPerBoard={SocketsPerBoard} CoresPerSocket={CoresPerSocket} "
                    "ThreadsPerCore={ThreadsPerCore} RealMemory={RealMemory} State=UNKNOWN").format(h=host, **hw)
        else:  # the client job and a worker job need two CPUs: oversubscribe a 1-CPU machine
            node = (f"NodeName=sqnode NodeAddr=127.0.0.1 NodeHostname={host} CPUs=2 "
                    f"RealMemory={hw['RealMemory']} State=UNKNOWN")
        (r / "plugstack.conf").write_text("")
        self.conf.write_text("\n".join([
            "ClusterName=sqtest", f"SlurmctldHost={host}(127.0.0.1)",
            f"SlurmctldPort={ctld_port}", f"SlurmdPort={d_port}",
            "SlurmUser=root", "SlurmdUser=root",
            "AuthType=auth/munge", "CredType=cred/munge", f"AuthInfo=socket={sock}",
            f"StateSaveLocation={r / 'state'}", f"SlurmdSpoolDir={r / 'spool'}",
            f"SlurmctldPidFile={r / 'slurmctld.pid'}", f"SlurmdPidFile={r / 'slurmd.pid'}",
            f"SlurmctldLogFile={self.log / 'slurmctld.log'}", f"SlurmdLogFile={self.log / 'slurmd.log'}",
            "SlurmctldDebug=info", "SlurmdDebug=info",
            "ProctrackType=proctrack/linuxproc", "TaskPlugin=task/none",
            "JobAcctGatherType=jobacct_gather/none", "AccountingStorageType=accounting_storage/none",
            "JobCompType=jobcomp/filetxt", f"JobCompLoc={self.log / 'jobcomp.log'}",
            "MpiDefault=none", "SelectType=select/cons_tres", "SelectTypeParameters=CR_Core",
            "SchedulerType=sched/backfill", "ReturnToService=2", "KillWait=30", "MinJobAge=300",
            "MailProg=/bin/true", f"PlugStackConfig={r / 'plugstack.conf'}",
            "SlurmdParameters=config_overrides",
            node,
            "PartitionName=debug Nodes=sqnode Default=YES MaxTime=INFINITE State=UP", ""]))
        self._spawn("slurmctld", [TOOLS["slurmctld"], "-D", "-i", "-f", str(self.conf)])
        self._spawn("slurmd", [TOOLS["slurmd"], "-D", "-N", "sqnode", "-f", str(self.conf)])
        self._wait(self._idle, 90, "sinfo to show the node idle")
        return self

    def _spawn(self, name, cmd):
        out = open(self.log / f"{name}.out", "wb")
        self.procs[name] = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=self.env,
                                            stdin=subprocess.DEVNULL, start_new_session=True)
        out.close()

    def _wait(self, cond, timeout_s, what):
        t_end = time.monotonic() + timeout_s
        while time.monotonic() < t_end:
            dead = [n for n, p in self.procs.items() if p.poll() is not None]
            if dead:
                pytest.fail(f"{', '.join(dead)} exited while waiting for {what}:\n{self.logs()}")
            if cond():
                return
            time.sleep(0.5)
        pytest.fail(f"timed out after {timeout_s} s waiting for {what}:\n{self.logs()}")

    def _idle(self):
        p = self.run("sinfo", "-h", "-N", "-o", "%N %T", check=False)
        return p.returncode == 0 and "sqnode idle" in p.stdout

    # -- use -----------------------------------------------------------------------------------
    def run(self, *cmd, check=True, timeout=60):
        p = subprocess.run([TOOLS.get(cmd[0]) or cmd[0], *cmd[1:]], capture_output=True, text=True,
                           env=self.env, timeout=timeout)
        if check:
            assert p.returncode == 0, f"{' '.join(cmd)}: {p.stdout}{p.stderr}"
        return p

    def queue(self):
        """job id -> (name, state) of the jobs in squeue (pending, running, completing)."""
        out = self.run("squeue", "-h", "-o", "%i %j %T").stdout
        return {f[0]: (f[1], f[2]) for f in (line.split() for line in out.splitlines()) if len(f) == 3}

    def jobcomp(self):
        """job id -> fields of SLURM's job completion log."""
        path = self.log / "jobcomp.log"
        jobs = {}
        for line in path.read_text().splitlines() if path.exists() else []:
            f = dict(kv.split("=", 1) for kv in line.split() if "=" in kv)
            if "JobId" in f:
                jobs[f["JobId"]] = f
        return jobs

    def wait_queue_empty(self, timeout_s=90):
        self._wait(lambda: not self.queue(), timeout_s, "the queue to empty")

    def logs(self, tail=40):
        parts = []
        for f in sorted(self.log.glob("*")):
            lines = f.read_text(errors="replace").splitlines()[-tail:]
            parts.append(f"--- {f.name}\n" + "\n".join(lines))
        return "\n".join(parts)

    # -- stop ----------------------------------------------------------------------------------
    def close(self):
        try:
            if self.procs.get("slurmctld") and self.procs["slurmctld"].poll() is None:
                self.run("scancel", "--user", str(os.getuid()), check=False)
                t_end = time.monotonic() + 20
                while time.monotonic() < t_end:
                    try:
                        if not self.queue():
                            break
                    except (AssertionError, subprocess.TimeoutExpired):
                        break
                    time.sleep(0.5)
        finally:
            for name in ("slurmd", "slurmctld", "munged"):
                p = self.procs.get(name)
                if p is not None and p.poll() is None:
                    p.terminate()
                    try:
                        p.wait(10)
                    except subprocess.TimeoutExpired:
                        p.kill()
                        p.wait(5)
            self._kill_leftovers()
            if self.log.exists():
                shutil.copytree(self.log, self.keep / "slurm-logs", dirs_exist_ok=True)
            shutil.rmtree(self.root, ignore_errors=True)

    def mine(self):
        """pids of the processes that belong to this cluster (its SLURM_CONF in their environment)."""
        tag = f"SLURM_CONF={self.conf}".encode()
        me, pids = os.getpid(), []
        for d in Path("/proc").iterdir():
            if not d.name.isdigit() or int(d.name) == me:
                continue
            try:
                if tag in (d / "environ").read_bytes().split(b"\0"):
                    pids.append(int(d.name))
            except OSError:
                pass
        return pids

    def _kill_leftovers(self):
        for _ in range(5):
            pids = self.mine()
            if not pids:
                return
            for pid in pids:
                try:
                    os.kill(pid, signal.SIGKILL)
                except OSError:
                    pass
            time.sleep(0.5)


@pytest.fixture
def slurm(tmp_path):
    c = SlurmCluster(tmp_path)
    try:
        yield c.start()
    finally:
        c.close()
        left = c.mine()
        assert not left, f"processes of the test cluster still running: {left}"


# -- helpers ---------------------------------------------------------------------------------------

def _rows(path):
    """Rows recorded so far in a CSV result file (complete lines only)."""
    if not path.exists():
        return 0
    return sum(1 for line in path.read_text().splitlines()[1:] if re.match(r"^[0-9a-f]{16,},", line))


def _bash(lines, work):
    """The README lines in bash: ``source scripts/env.sh`` in the checkout, the rest in ``work``."""
    script = ["set -e"]
    for line in lines:
        if line.startswith("source "):
            script += [f"cd {shlex.quote(str(REPO))}", line, f"cd {shlex.quote(str(work))}"]
        else:
            script.append(line)
    return ["bash", "-c", "\n".join(script)]


def _job_ids(text):
    return re.findall(r"slurm: submitted job (\d+)", text)


def _same_as_local(df, local):
    assert len(df) == GRID_POINTS and df["key"].is_unique, df[["key", "outcome"]]
    assert set(df["key"]) == set(local.index)
    for _, r in df.iterrows():
        ref = local.loc[r["key"]]
        for c in SAME:
            x, y = r[c], ref[c]
            if isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y):
                continue
            assert x == y, f"{c} of {r['key'][:12]}: SLURM {x!r} != local {y!r}"


def _local_reference(smoke_line, work):
    """The smoke line's grid and trial settings run locally (its --slurm options dropped)."""
    argv = shlex.split(smoke_line)
    assert argv[:2] == ["soft_quad_sweep", "run"], smoke_line
    cut = argv.index("--slurm")
    assert all(a.startswith("--slurm") or argv[i - 1].startswith("--slurm-") for i, a in
               enumerate(argv) if i >= cut), "the --slurm options come last in the README line"
    args = argv[2:cut]
    o = args.index("-o")
    args[o + 1] = str(work / "local.csv")
    p = subprocess.run(_bash(["source scripts/env.sh",
                              shlex.join(["soft_quad_sweep", "run", *args, "-j", "2", "--no-progress"])], work),
                       capture_output=True, text=True, env=env(), timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    return read_results(work / "local.csv").set_index("key")


# -- the test --------------------------------------------------------------------------------------

def test_readme_slurm_recipe_on_a_single_node_cluster(slurm, tmp_path):
    t0 = time.monotonic()
    blocks = _readme_blocks(SWEEP_README)
    assert _readme_blocks(MAIN_README) == blocks, "README.md's cluster blocks differ from the sweep README's"
    login = [x for x in blocks[MARK_COMMANDS].splitlines() if x.strip()]
    batch = [x for x in blocks[MARK_SBATCH].splitlines() if x.strip()]
    assert login[0] == batch[0] == "source scripts/env.sh"
    smoke = next(x for x in login if " -o slurm_smoke.csv " in x)
    smoke_batch = next(x for x in batch if " -o slurm_batch.csv " in x)

    local = _local_reference(smoke, _mkdir(tmp_path / "local"))
    assert len(local) == GRID_POINTS

    # 0. options SLURM refuses are reported before anything is submitted
    work = _mkdir(tmp_path / "refused")
    bad = smoke.replace("--slurm ", "--slurm --slurm-partition nosuch ", 1)
    p = subprocess.run(_bash(["source scripts/env.sh", bad], work), capture_output=True, text=True,
                       env=slurm.env, timeout=120)
    assert p.returncode == 2 and "SLURM refuses the worker jobs" in p.stderr, p.stdout + p.stderr
    assert "partition" in p.stderr and not slurm.queue() and not slurm.jobcomp()

    # 1. on the "login node": a worker job is cancelled once the first trial is in
    work = _mkdir(tmp_path / "login")
    out = work / "slurm_smoke.csv"
    log_path = work / "client.log"
    with open(log_path, "wb") as log:
        client = subprocess.Popen(_bash(["source scripts/env.sh", smoke], work), stdout=log,
                                  stderr=subprocess.STDOUT, env=slurm.env, start_new_session=True)
    killed, rows_at_kill = None, None
    try:
        t_end = time.monotonic() + 300
        while client.poll() is None and time.monotonic() < t_end:
            if killed is None and _rows(out) >= 1:
                running = [j for j, (name, st) in slurm.queue().items()
                           if name == "soft_quad_sweep" and st == "RUNNING"]
                if running:
                    rows_at_kill = _rows(out)
                    killed = running[0]
                    slurm.run("scancel", killed)
            time.sleep(0.2)
        rc = client.wait(timeout=5)
    finally:
        if client.poll() is None:
            os.killpg(client.pid, signal.SIGKILL)
    text = log_path.read_text(errors="replace")
    assert rc == 0, f"{text}\n{slurm.logs()}"
    assert killed is not None and rows_at_kill < GRID_POINTS, f"no job cancelled mid-sweep\n{text}"
    df = read_results(out)
    _same_as_local(df, local)               # every trial exactly once, as locally
    ids = _job_ids(text)
    assert killed in ids and len(ids) >= 2, text
    if re.search(rf"job\(s\) [\d ]*\b{killed}\b[\d ]* left the queue", text):
        assert len(ids) >= 3, f"no replacement job submitted\n{text}"
    assert "progress: 8/8 trials" in text and "slurm: cancelled the worker jobs" in text, text
    slurm.wait_queue_empty()
    comp = slurm.jobcomp()
    assert set(ids) <= set(comp), f"jobs missing from SLURM's completion log: {set(ids) - set(comp)}"
    assert comp[killed]["JobState"] == "CANCELLED" and comp[killed]["Name"] == "soft_quad_sweep"
    phase1_s = time.monotonic() - t0

    # 2. the client as a batch job (the README's sweep.sbatch): its job is cancelled after two
    #    trials, then the same sbatch line again resumes
    work = _mkdir(tmp_path / "batch")
    (work / "sweep.sbatch").write_text(blocks[MARK_SCRIPT])
    out = work / "slurm_batch.csv"

    def submit():
        p = subprocess.run(_bash(["source scripts/env.sh", smoke_batch], work), capture_output=True,
                           text=True, env=slurm.env, timeout=60)
        assert p.returncode == 0, p.stdout + p.stderr
        m = re.search(r"Submitted batch job (\d+)", p.stdout)
        assert m, p.stdout
        return m.group(1)

    first = submit()
    t_end = time.monotonic() + 300
    while _rows(out) < 2 and first in slurm.queue() and time.monotonic() < t_end:
        time.sleep(0.2)
    rows_at_cancel = _rows(out)
    slurm.run("scancel", first)
    slurm.wait_queue_empty()                # the client cancelled its worker jobs on SIGTERM
    first_log = _text(work / f"soft_quad_sweep_client-{first}.log")
    assert 2 <= rows_at_cancel < GRID_POINTS, f"client not cancelled mid-sweep\n{first_log}"
    before = read_results(out)
    assert 2 <= len(before) < GRID_POINTS and before["key"].is_unique, first_log
    assert "signal 15" in first_log and "slurm: cancelled the worker jobs" in first_log, first_log

    second = submit()
    slurm.wait_queue_empty(timeout_s=300)
    second_log = _text(work / f"soft_quad_sweep_client-{second}.log")
    comp = slurm.jobcomp()
    assert comp[first]["JobState"] == "CANCELLED", comp[first]
    assert comp[second]["JobState"] == "COMPLETED", f"{comp[second]}\n{second_log}"
    assert f"{len(before)} already done" in second_log, second_log
    df = read_results(out)
    _same_as_local(df, local)
    done_before = dict(zip(before["key"], before["finished_unix"]))
    after = dict(zip(df["key"], df["finished_unix"]))
    assert all(after[k] == t for k, t in done_before.items()), "a trial was run twice"
    worker_ids = _job_ids(first_log) + _job_ids(second_log)
    assert worker_ids and set(worker_ids) <= set(comp)
    assert all(comp[j]["Name"] == "soft_quad_sweep" for j in worker_ids)
    assert not slurm.queue()
    print(f"slurm test: login-node phase {phase1_s:.0f} s (worker job {killed} cancelled at "
          f"{rows_at_kill}/{GRID_POINTS} trials; jobs {' '.join(ids)}); batch phase "
          f"{time.monotonic() - t0 - phase1_s:.0f} s (client job {first} cancelled at "
          f"{len(before)}/{GRID_POINTS}, job {second} ran the other {GRID_POINTS - len(before)})")


def _text(path):
    return path.read_text(errors="replace") if path.exists() else f"({path.name} was not written)"


def _mkdir(p):
    p.mkdir(parents=True, exist_ok=True)
    return p
