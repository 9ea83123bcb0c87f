"""``run --slurm`` options without a cluster: parsing, validation messages, the
worker job script dask-jobqueue would submit, and the log-file progress lines.
(The real cluster: test_sweep_slurm.py.)"""
import sys
from pathlib import Path

import pytest

from soft_quad_sweep import cli
from soft_quad_sweep.executor import LineProgress
from soft_quad_sweep.slurm import SlurmError, SlurmOptions, cluster_kwargs, memory_bytes, walltime_s

GRID = ["--axis", "rho=0.05", "--fixed", "D=0.2", "--fixed", "x_d=0.1", "--fixed", "f=0.8",
        "--fixed", "delta_t=0.42"]


@pytest.mark.parametrize("text,seconds", [("00:10:00", 600), ("30", 1800), ("5:30", 330),
                                          ("1-00:00:00", 86400), ("2-12", 216000), ("1-0:30", 88200)])
def test_walltime_formats(text, seconds):
    assert walltime_s(text) == seconds


@pytest.mark.parametrize("text", ["1h", "00:00:00", "1:2:3:4", "", "-5", "nan"])
def test_bad_walltime_is_explained(text):
    with pytest.raises(SlurmError, match="HH:MM:SS|longer than 0"):
        walltime_s(text)


def test_memory():
    assert memory_bytes("2GB") == 2 * 10 ** 9 and memory_bytes("2GiB") == 2 * 2 ** 30
    for bad in ("lots", "0GB", "-1GB", ""):
        with pytest.raises(SlurmError, match="--slurm-memory"):
            memory_bytes(bad)


def test_options_validate():
    o = SlurmOptions().validate()
    assert (o.jobs, o.cores, o.walltime, o.partition) == (2, 8, "01:00:00", None)
    assert o.job_memory() == "16384MiB"       # 2 GiB per core by default
    for bad, what in [(dict(jobs=0), "--slurm-jobs"), (dict(cores=-1), "--slurm-cores"),
                      (dict(partition="a b"), "--slurm-partition"), (dict(walltime="soon"), "walltime"),
                      (dict(memory="much"), "--slurm-memory"), (dict(account="x;y"), "--slurm-account")]:
        with pytest.raises(SlurmError, match=what):
            SlurmOptions(**bad).validate()


def _main(argv, capsys):
    rc = cli.main(argv)
    return rc, capsys.readouterr().err


@pytest.mark.parametrize("extra,message", [
    (["--slurm-jobs", "2"], "--slurm-jobs needs --slurm"),
    (["--slurm", "--scheduler", "tcp://127.0.0.1:1"], "drop --scheduler"),
    (["--slurm", "--backend", "dask"], "drop --backend"),
    (["--slurm", "-j", "2"], "--slurm-jobs and --slurm-cores"),
    (["--slurm", "--slurm-walltime", "1h"], "HH:MM:SS"),
    (["--slurm", "--slurm-memory", "64"], "--slurm-memory"),
])
def test_cli_rejects_bad_slurm_options(tmp_path, capsys, extra, message):
    rc, err = _main(["run", "-o", str(tmp_path / "x.csv"), *GRID, "--no-progress", *extra], capsys)
    assert rc == 2 and message in err, err
    assert not (tmp_path / "x.csv").exists()


def test_cli_says_where_sbatch_is_missing(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))
    rc, err = _main(["run", "-o", str(tmp_path / "x.csv"), *GRID, "--no-progress", "--slurm"], capsys)
    assert rc == 2 and "sbatch" in err and "login node" in err, err


def test_worker_job_script(tmp_path, monkeypatch):
    """What a worker job asks SLURM for and runs: the workspace's env.sh, one thread per process."""
    monkeypatch.setenv("SOFT_QUAD_ROOT", "/opt/soft quad")
    from dask_jobqueue import SLURMCluster

    o = SlurmOptions(partition="compute", jobs=3, cores=4, memory="8GB", walltime="02:00:00",
                     account="lab").validate()
    with SLURMCluster(**cluster_kwargs(o, tmp_path)) as cluster:
        script = cluster.job_script()
    for line in ("#SBATCH -p compute", "#SBATCH -A lab", "#SBATCH --cpus-per-task=4", "#SBATCH --mem=8G",
                 "#SBATCH -t 02:00:00", "#SBATCH -J soft_quad_sweep", "source '/opt/soft quad/scripts/env.sh'",
                 "export OMP_NUM_THREADS=1", f"{sys.executable} -m distributed.cli.dask_worker"):
        assert line in script, script
    assert "--nthreads 1" in script and "--nworkers 4" in script, script
    assert str(Path(tmp_path)) in script          # job logs go to the log directory


def test_line_progress(capsys):
    bar = LineProgress(total=10, initial=2, every_s=0.0)
    bar.set_postfix_str("ok:1")
    bar.update(1)
    bar.write("slurm: something")
    bar.close()
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("progress: 3/10 trials (30.0 %)") and err[0].endswith("; ok:1"), err
    assert err[1] == "slurm: something"
    assert err[2].startswith("progress: 3/10 trials")


class _FakeJob:
    def __init__(self, job_id):
        self.job_id = job_id

    async def close(self):
        pass


class _FakeCluster:
    """The parts of SLURMCluster that SlurmWorkers.poll uses; scale() 'submits' numbered jobs."""

    def __init__(self):
        self.workers, self.worker_spec, self._n = {}, {}, 0

    def scale(self, jobs):
        while len(self.worker_spec) < jobs:
            self._n += 1
            self.worker_spec[f"w{self._n}"] = {}
        for name in self.worker_spec:
            self.workers.setdefault(name, _FakeJob(str(100 + int(name[1:]))))

    def sync(self, fn, *args):
        import asyncio
        return asyncio.run(fn(*args))


class _FakeClient:
    @staticmethod
    def scheduler_info():
        return {"workers": {}}


def _keeper(monkeypatch, queue, **kw):
    from soft_quad_sweep.slurm import SlurmWorkers

    log = []
    sw = SlurmWorkers(SlurmOptions(jobs=2, cores=1, walltime="00:10:00", **kw), "x.csv", log=log.append)
    sw.cluster, sw.client = _FakeCluster(), _FakeClient()
    sw.cluster.scale(2)
    monkeypatch.setattr(sw, "_queued", lambda ids: {j: queue[j] for j in ids if j in queue})
    return sw, log


def test_jobs_that_end_are_replaced(monkeypatch):
    queue = {"101": "RUNNING", "102": "RUNNING"}
    sw, log = _keeper(monkeypatch, queue, max_replacements=1)
    assert sw.poll(force=True) and sw.submitted == ["101", "102"]
    # a job that ran its walltime: replaced, not counted against the limit
    sw._running_since["101"] -= 600
    del queue["101"]
    queue["103"] = "PENDING"
    assert sw.poll(force=True)
    assert any("101 reached their walltime" in x for x in log) and sw.replacements == 0
    assert sw.poll(force=True)        # the new job is seen at the next poll
    assert sw.submitted == ["101", "102", "103"] and sw.ended == ["101"]
    # one that ended early (scancel): replaced, counted
    del queue["102"]
    queue["104"] = "PENDING"
    assert sw.poll(force=True)
    assert any("102 left the queue before their walltime" in x for x in log) and sw.replacements == 1
    assert sw.poll(force=True)
    assert sorted(sw._active.values()) == ["103", "104"]
    # the next early end is over the limit: the sweep is told to stop
    del queue["103"]
    assert not sw.poll(force=True)
    assert "stopping" in log[-1] and "rerun to resume" in log[-1]
