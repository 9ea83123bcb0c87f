"""Graph runner: the equivalent of a ROS 2 launch file on machines without
``launch`` (ROS-free core, standard library only).

A :class:`NodeSpec` names a console script the way ``ros2 run`` does
(package, executable), with YAML parameter files, single parameter
overrides and remappings; :class:`GraphRunner` starts each node as its own
process group, streams its output with a ``[name]`` prefix into one log,
forwards SIGINT/SIGTERM, and stops everything on the first unexpected exit
with a message that names the node, its exit code and the tail of its output.

Stopping order: SIGINT (what ``ros2 launch`` sends on Ctrl-C) to every node
but the first started, together; once they have exited, to the first (the
sink, the recorder when there is one); each escalates to SIGTERM and then
SIGKILL after ``stop_timeout_s``. A node that exits on its own while the graph runs is a
failure unless its spec says ``required=False``.
"""
from __future__ import annotations

import json
import os
import shlex
import signal
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path


class GraphError(RuntimeError):
    """A node could not be started, or exited while the graph was running."""


def format_value(v) -> str:
    """A parameter value as ``-p name:=VALUE`` text (YAML, as ros2 parses it).

    Strings are always quoted, so that '' stays a string and 'true' or '1'
    do not turn into a bool or a number.
    """
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(format_value(x) for x in v) + "]"
    return str(v)


@dataclass
class NodeSpec:
    """One node of the graph, as ``ros2 run <package> <executable>`` would start it."""

    name: str
    package: str
    executable: str
    param_files: list[Path] = field(default_factory=list)
    params: dict = field(default_factory=dict)
    remaps: dict = field(default_factory=dict)
    extra_args: list[str] = field(default_factory=list)
    env: dict = field(default_factory=dict)
    required: bool = True

    def ros_args(self) -> list[str]:
        args = ["--ros-args", "-r", f"__node:={self.name}"]
        for f in self.param_files:
            args += ["--params-file", str(f)]
        for k, v in self.params.items():
            args += ["-p", f"{k}:={format_value(v)}"]
        for a, b in self.remaps.items():
            args += ["-r", f"{a}:={b}"]
        return args


def find_executable(package: str, executable: str, install_dirs: Iterable[Path] = ()) -> list[str]:
    """The command that starts ``package``'s ``executable``.

    Looks in ``<prefix>/lib/<package>/<executable>`` of the given install
    prefixes (a colcon workspace's ``install/<package>``), then of every
    prefix on AMENT_PREFIX_PATH: exactly where ``ros2 run`` looks.
    """
    prefixes = [Path(p) for p in install_dirs]
    prefixes += [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    for pre in prefixes:
        for cand in (pre / "lib" / package / executable, pre / package / "lib" / package / executable):
            if cand.is_file() and os.access(cand, os.X_OK):
                return [str(cand)]
    raise GraphError(
        f"executable '{executable}' of package '{package}' not found under lib/{package}/ of "
        f"{[str(p) for p in prefixes] or 'AMENT_PREFIX_PATH (empty)'}: run scripts/setup.sh "
        f"and source scripts/env.sh")


class _Proc:
    def __init__(self, spec: NodeSpec, popen: subprocess.Popen, tail_lines: int = 40):
        self.spec = spec
        self.popen = popen
        self.tail: deque[str] = deque(maxlen=tail_lines)
        self.stopping = False


class GraphRunner:
    """Start, watch and stop a set of node processes.

    ``log`` receives every output line (prefixed ``[node] ``); by default it is
    written to ``log_path`` if given, and echoed to stdout when ``echo`` is true.
    """

    def __init__(self, specs: list[NodeSpec], install_dirs: Iterable[Path] = (),
                 log_path: Path | None = None, echo: bool = False, stop_timeout_s: float = 10.0,
                 env: dict | None = None):
        names = [s.name for s in specs]
        if len(set(names)) != len(names):
            raise GraphError(f"duplicate node names in graph: {names}")
        self.specs = specs
        self.install_dirs = list(install_dirs)
        self.stop_timeout_s = stop_timeout_s
        self.env = dict(os.environ if env is None else env)
        self.env.setdefault("PYTHONUNBUFFERED", "1")
        self.procs: list[_Proc] = []
        self._log_fh = open(log_path, "a", buffering=1) if log_path else None
        self._echo = echo
        self._lock = threading.Lock()
        self._threads: list[threading.Thread] = []
        self.failure: str | None = None
        self._signal_received: int | None = None
        self._old_handlers: dict = {}

    # -- output -------------------------------------------------------------
    def _emit(self, line: str) -> None:
        with self._lock:
            if self._log_fh:
                self._log_fh.write(line + "\n")
            if self._echo:
                sys.stdout.write(line + "\n")
                sys.stdout.flush()

    def _pump(self, proc: _Proc) -> None:
        assert proc.popen.stdout is not None
        for raw in proc.popen.stdout:
            line = raw.decode(errors="replace").rstrip("\n")
            proc.tail.append(line)
            self._emit(f"[{proc.spec.name}] {line}")

    # -- lifecycle ----------------------------------------------------------
    def command_for(self, spec: NodeSpec) -> list[str]:
        return find_executable(spec.package, spec.executable, self.install_dirs) + spec.extra_args + spec.ros_args()

    def start(self) -> None:
        for spec in self.specs:
            cmd = self.command_for(spec)
            env = dict(self.env)
            env.update({k: str(v) for k, v in spec.env.items()})
            self._emit(f"[runner] starting {spec.name}: {shlex.join(cmd)}")
            try:
                p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env,
                                     start_new_session=True)
            except OSError as e:
                self.stop()
                raise GraphError(f"could not start {spec.name} ({cmd[0]}): {e}") from e
            proc = _Proc(spec, p)
            self.procs.append(proc)
            t = threading.Thread(target=self._pump, args=(proc,), daemon=True)
            t.start()
            self._threads.append(t)

    def check(self) -> None:
        """Raise GraphError if a required node has exited."""
        for proc in self.procs:
            rc = proc.popen.poll()
            if rc is not None and not proc.stopping and proc.spec.required:
                tail = "\n    ".join(list(proc.tail)[-15:])
                self.failure = (f"node '{proc.spec.name}' exited with code {rc} while the graph was "
                                f"running; its last output:\n    {tail}")
                raise GraphError(self.failure)

    def alive(self) -> dict[str, bool]:
        return {p.spec.name: p.popen.poll() is None for p in self.procs}

    def cpu_times(self) -> dict[str, float]:
        """CPU time [s, user + system] each running node has used so far (Linux /proc; {} elsewhere)."""
        out = {}
        for p in self.procs:
            t = process_cpu_s(p.popen.pid)
            if t is not None:
                out[p.spec.name] = t
        return out

    def _signal(self, proc: _Proc, sig: int) -> None:
        try:
            os.killpg(proc.popen.pid, sig)
        except ProcessLookupError:
            pass

    def _stop_procs(self, procs: list[_Proc], sig: int) -> dict[str, int | None]:
        codes = {}
        for proc in procs:
            proc.stopping = True
            if proc.popen.poll() is None:
                self._signal(proc, sig)
        for proc in procs:
            deadline = time.monotonic() + self.stop_timeout_s
            escalation = [signal.SIGTERM, signal.SIGKILL]
            while proc.popen.poll() is None:
                if time.monotonic() > deadline:
                    if not escalation:
                        break
                    s = escalation.pop(0)
                    self._emit(f"[runner] {proc.spec.name} did not stop in {self.stop_timeout_s:.0f} s; "
                               f"sending {signal.Signals(s).name}")
                    self._signal(proc, s)
                    deadline = time.monotonic() + self.stop_timeout_s
                time.sleep(0.02)
            codes[proc.spec.name] = proc.popen.poll()
        return codes

    def stop(self, sig: int = signal.SIGINT) -> dict[str, int | None]:
        """Stop every node; returns exit codes.

        The first node started (the graph's sink: the recorder, when there is one) stops last,
        after every other node has exited, so that it still acknowledges what they send while they
        shut down. The others are signalled together (in reverse start order) and waited for
        together: each waits for its own readers' acknowledgements, which come at the writers'
        next heartbeat (0.1 s apart with the graph's Fast DDS profile, 3 s with Fast DDS's
        default), so one after the other they would add up.
        """
        codes = {}
        if len(self.procs) > 1:
            codes.update(self._stop_procs(list(reversed(self.procs[1:])), sig))
        if self.procs:
            codes.update(self._stop_procs([self.procs[0]], sig))
        for t in self._threads:
            t.join(timeout=2)
        for name, rc in codes.items():
            self._emit(f"[runner] {name} exited with code {rc}")
        return codes

    def close(self) -> None:
        if self._log_fh:
            self._log_fh.close()
            self._log_fh = None

    # -- signals ------------------------------------------------------------
    def install_signal_handlers(self) -> None:
        """SIGINT/SIGTERM to the runner stop the graph (checked by ``wait``)."""
        def handler(signum, _frame):
            self._signal_received = signum
        for s in (signal.SIGINT, signal.SIGTERM):
            self._old_handlers[s] = signal.signal(s, handler)

    def restore_signal_handlers(self) -> None:
        for s, h in self._old_handlers.items():
            signal.signal(s, h)
        self._old_handlers.clear()

    @property
    def interrupted(self) -> int | None:
        return self._signal_received

    def wait(self, until: Callable[[], bool], timeout_s: float | None = None, poll_s: float = 0.05) -> str:
        """Wait until ``until()`` is true; returns 'done', 'timeout' or 'interrupted'.

        Raises GraphError as soon as a required node exits.
        """
        end = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            self.check()
            if self._signal_received is not None:
                return "interrupted"
            if until():
                return "done"
            if end is not None and time.monotonic() > end:
                return "timeout"
            time.sleep(poll_s)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()
        self.close()
        return False


def process_cpu_s(pid: int) -> float | None:
    """User + system CPU time [s] of process ``pid`` from /proc/<pid>/stat; None if unavailable."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None
