"""Test double for NI-DAQmx below NI's real ``nidaqmx`` Python package.

Like NI's own unit tests (nidaqmx-python tests/unit/conftest.py patch
``nidaqmx._library_interpreter.LibraryInterpreter``), we replace the
interpreter layer: the real ``nidaqmx.Task``, channel collections, timing and
``write``/``read`` code runs unchanged and talks to :class:`FakeInterpreter`,
which behaves like a PCI-6703 (AO) and a PCI-6255 (AI) named by
FAKE_DAQ_DEVICES (default "Dev1,Dev2").

Every call that matters is appended as one JSON line to $FAKE_DAQ_LOG (if
set) and kept in ``FakeInterpreter.calls``. The AI voltages come from
$FAKE_DAQ_AI_VOLTS ("1.5,2.0" = PSE530 and PFM711 outputs).
"""
from __future__ import annotations

import json
import os
import re
import threading

import numpy

_LOCK = threading.Lock()
CALLS: list = []

# attribute ids used by nidaqmx 1.7 (see nidaqmx/task/_task.py, _channels)
_TASK_CHANNELS = 0x1273
_TASK_NAME = 0x1276
_TASK_NUM_CHANS = 0x2181
_CHAN_TYPE = 0x187F
_AVAIL_SAMP = 0x1223
_CHANNEL_TYPE_AO = 10102   # nidaqmx.constants.ChannelType.ANALOG_OUTPUT
_CHANNEL_TYPE_AI = 10100   # nidaqmx.constants.ChannelType.ANALOG_INPUT
_USAGE_AI_VOLTAGE = 10322  # nidaqmx.constants.UsageTypeAI.VOLTAGE


def _log(event: str, **kw):
    rec = {"event": event, **kw}
    with _LOCK:
        CALLS.append(rec)
        path = os.environ.get("FAKE_DAQ_LOG")
        if path:
            with open(path, "a") as fh:
                fh.write(json.dumps(rec) + "\n")
                fh.flush()
                os.fsync(fh.fileno())


def _expand(spec: str) -> list[str]:
    """'Dev1/ao0:14, Dev2/ai0' -> ['Dev1/ao0', ..., 'Dev1/ao14', 'Dev2/ai0']."""
    out = []
    for part in [p.strip() for p in spec.split(",") if p.strip()]:
        m = re.fullmatch(r"(\w+)/([a-z]+)(\d+)(?::(\d+))?", part)
        if not m:
            raise _err(-200170, f"Physical channel specified does not exist: {part}")
        dev, kind, a, b = m.group(1), m.group(2), int(m.group(3)), m.group(4)
        b = a if b is None else int(b)
        step = 1 if b >= a else -1
        out += [f"{dev}/{kind}{i}" for i in range(a, b + step, step)]
    return out


def _err(code, msg):
    from nidaqmx.errors import DaqError
    return DaqError(msg, code)


class _FakeTask:
    def __init__(self, name):
        self.name = name
        self.channels: list[str] = []
        self.kind = None
        self.running = False
        self.rate = None
        self.reads = 0


class FakeInterpreter:
    """Just enough of nidaqmx._base_interpreter.BaseInterpreter for this package."""

    driver_version = (24, 5, 0)

    def __init__(self, *args, **kwargs):
        self._tasks: dict[int, _FakeTask] = {}
        self._devices = [d.strip() for d in os.environ.get("FAKE_DAQ_DEVICES", "Dev1,Dev2").split(",")]

    def __getattr__(self, name):
        raise NotImplementedError(f"FakeInterpreter.{name} is not implemented")

    # --- tasks ---
    def create_task(self, session_name):
        h = len(self._tasks) + 1
        self._tasks[h] = _FakeTask(session_name)
        _log("create_task", task=session_name)
        return h, True

    def hash_task_handle(self, task):
        return hash(task)

    def clear_task(self, task):
        t = self._tasks.pop(task, None)
        _log("clear_task", task=t.name if t else None)

    def start_task(self, task):
        self._tasks[task].running = True
        _log("start_task", task=self._tasks[task].name)

    def stop_task(self, task):
        self._tasks[task].running = False
        _log("stop_task", task=self._tasks[task].name)

    def task_control(self, task, action):
        _log("task_control", task=self._tasks[task].name, action=action)

    def get_task_attribute_string(self, task, attribute):
        t = self._tasks[task]
        if attribute == _TASK_CHANNELS:
            return ",".join(t.channels)
        if attribute == _TASK_NAME:
            return t.name
        raise NotImplementedError(f"task attribute {attribute:#x}")

    def get_task_attribute_uint32(self, task, attribute):
        if attribute == _TASK_NUM_CHANS:
            return len(self._tasks[task].channels)
        raise NotImplementedError(f"task attribute {attribute:#x}")

    def get_chan_attribute_int32(self, task, channel, attribute):
        if attribute == _CHAN_TYPE:
            return _CHANNEL_TYPE_AO if self._tasks[task].kind == "ao" else _CHANNEL_TYPE_AI
        if attribute == 0x695:    # ai_meas_type
            return _USAGE_AI_VOLTAGE
        raise NotImplementedError(f"channel attribute {attribute:#x}")

    def get_read_attribute_string(self, task, attribute):
        if attribute == 0x1823:   # channels to read
            return ",".join(self._tasks[task].channels)
        raise NotImplementedError(f"read attribute {attribute:#x}")

    def get_read_attribute_uint32(self, task, attribute):
        if attribute in (_AVAIL_SAMP, 0x31E8):   # avail_samp_per_chan (per-chan on DAQmx >= 24.5)
            t = self._tasks[task]
            return 5 if t.running else 0
        raise NotImplementedError(f"read attribute {attribute:#x}")

    # --- channels ---
    def _add(self, task, physical_channel, kind):
        names = _expand(physical_channel)
        for n in names:
            dev = n.split("/")[0]
            if dev not in self._devices:
                raise _err(-200220, f"Device identifier is invalid: {dev}")
        t = self._tasks[task]
        t.kind = kind
        t.channels += names
        return names

    def create_ao_voltage_chan(self, task, physical_channel, name_to_assign_to_channel, min_val,
                               max_val, units, custom_scale_name):
        names = self._add(task, physical_channel, "ao")
        _log("add_ao_voltage_chan", task=self._tasks[task].name, physical_channel=physical_channel,
             channels=names, min_val=min_val, max_val=max_val, units=int(units))

    def create_ai_voltage_chan(self, task, physical_channel, name_to_assign_to_channel,
                               terminal_config, min_val, max_val, units, custom_scale_name):
        names = self._add(task, physical_channel, "ai")
        _log("add_ai_voltage_chan", task=self._tasks[task].name, physical_channel=physical_channel,
             channels=names, terminal_config=int(terminal_config), min_val=min_val, max_val=max_val)

    def cfg_samp_clk_timing(self, task, rate, source, active_edge, sample_mode, samps_per_chan):
        self._tasks[task].rate = rate
        _log("cfg_samp_clk_timing", task=self._tasks[task].name, rate=rate,
             sample_mode=int(sample_mode), samps_per_chan=samps_per_chan)

    # --- data ---
    def write_analog_f64(self, task, num_samps_per_chan, auto_start, timeout, data_layout, write_array):
        t = self._tasks[task]
        if t.kind != "ao":
            raise _err(-200477, "write on a task without output channels")
        data = numpy.asarray(write_array, dtype=float).reshape(len(t.channels), num_samps_per_chan)
        if numpy.any(data < -10.0) or numpy.any(data > 10.0) or not numpy.all(numpy.isfinite(data)):
            raise _err(-200561, f"value out of range: {data.ravel().tolist()}")
        if auto_start:
            t.running = True
        _log("write", task=t.name, data=data[:, -1].tolist(), auto_start=bool(auto_start))
        return num_samps_per_chan

    def read_analog_f64(self, task, num_samps_per_chan, timeout, fill_mode, read_array):
        t = self._tasks[task]
        volts = [float(x) for x in os.environ.get("FAKE_DAQ_AI_VOLTS", "1.0,1.0").split(",")]
        n = num_samps_per_chan
        arr = numpy.asarray(read_array).reshape(len(t.channels), n) if read_array.size else read_array
        for c in range(len(t.channels)):
            arr[c, :] = volts[c % len(volts)]
        t.reads += 1
        return read_array, n


def install():
    """Substitute the interpreter layer of the real nidaqmx package (process-wide)."""
    import nidaqmx._library_interpreter as li
    li.LibraryInterpreter = FakeInterpreter
