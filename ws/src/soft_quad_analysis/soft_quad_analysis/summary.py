"""Run summaries and comparisons from bags (ROS-free; rosbags + numpy).

Where the figures come from (topic names relative to ``--namespace``, default
``/``; a topic with the expected type whose name ends in the same relative
name is used if the exact name is absent):

* motion: ``odom`` (nav_msgs/Odometry), the planar pose of ``base_link``
  (the front coupler) -> :func:`soft_quad_core.measures.measure_run`: peak
  speed over a window (default 1/30 s, a 30 fps video's frame period) and over
  1/60 s, net speed along the initial heading, path-length speed, mean and
  peak yaw rate, achieved turn radius and the angular speed per turn radius of
  the commanded lambda; each named by what it is;
* energy: ``energy`` (EnergyState) when present and in the gauge convention,
  else recomputed from ``supply/pressure`` (FluidPressure, absolute -> gauge)
  and ``supply/flow`` (SupplyFlow) with eq. (26); both are reported when both
  are available (``--energy-source`` forces one);
* gait parameters: the effective values of the ``gait_command`` messages
  (GaitCommand; 0 means "keep" for frequency, stride radius, duty cycle,
  x_d and delta_t, so commands are folded in order), the figures measured
  from ``limb_curves`` (frequency from the phase, duty cycle from the stance
  flags, body bending phi_B), and the bag's ``custom_data`` entries whose
  key starts with ``soft_quad.`` (the recorder's ``metadata`` parameter, e.g.
  ``soft_quad.gait=trot``, for runs whose gait was set by parameters);
* robot model (for RViz/Foxglove): ``robot_description`` (std_msgs/String),
  ``/tf`` and ``/tf_static`` (tf2_msgs/TFMessage): how many messages, the
  /tf rate over the bag's log times and whether the description was
  recorded transient-local (read without decoding the messages);
* time: a message's ``header.stamp`` when it has one that is non-zero (the
  time the sample is for; sim time in simulation), else the bag's receive
  (log) time. ``--time-source log`` uses the log time throughout.
"""
from __future__ import annotations

import json
import math
from dataclasses import asdict
from pathlib import Path

import numpy as np

from soft_quad_core import constants as C
from soft_quad_core import measures

from . import bagio, metrics

T_ODOM = ('odom', 'nav_msgs/msg/Odometry')
T_ENERGY = ('energy', 'soft_quad_msgs/msg/EnergyState')
T_PRESSURE = ('supply/pressure', 'sensor_msgs/msg/FluidPressure')
T_FLOW = ('supply/flow', 'soft_quad_msgs/msg/SupplyFlow')
T_GAIT = ('gait_command', 'soft_quad_msgs/msg/GaitCommand')
T_LIMB = ('limb_curves', 'soft_quad_msgs/msg/LimbCurves')
T_PMA = ('pma_pressures', 'soft_quad_msgs/msg/PmaPressures')
T_CMD = ('cmd_vel', 'geometry_msgs/msg/Twist')
T_DESCRIPTION = ('robot_description', 'std_msgs/msg/String')
T_TF = ('tf', 'tf2_msgs/msg/TFMessage')
T_TF_STATIC = ('tf_static', 'tf2_msgs/msg/TFMessage')
#: topics whose log times are read but whose messages are not decoded
TIMING_ONLY = (T_DESCRIPTION, T_TF, T_TF_STATIC)

GAIT_NAMES = {0: 'stand', 1: 'trot', 2: 'crawl'}
#: the energy counter counts as reset inside the recording when the time it had integrated by
#: its first message exceeds the bag's time before that message by at most this much [s]
COUNTER_START_TOLERANCE_S = 0.05
#: relative difference above which the energy topic and the eq. (26) recomputation over the same
#: window are reported as disagreeing
ENERGY_AGREEMENT_REL = 0.01


def resolve_topic(available: dict[str, str], rel: str, msgtype: str, namespace: str = '/'):
    """Absolute topic name in the bag for relative name ``rel`` (None if absent)."""
    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    exact = f'{ns}/{rel}'
    if exact in available and available[exact] == msgtype:
        return exact
    cands = [n for n, t in available.items() if t == msgtype and (n == '/' + rel or n.endswith('/' + rel))]
    return cands[0] if len(cands) == 1 else None


def _stamp(msg, log_ns: int, time_source: str) -> float:
    if time_source == 'header':
        h = getattr(msg, 'header', None)
        if h is not None and (h.stamp.sec or h.stamp.nanosec):
            return h.stamp.sec + h.stamp.nanosec * 1e-9
    return log_ns * 1e-9


def _durability(conn) -> str:
    """'transient_local' / 'volatile' / '' of a connection's recorded (offered) QoS."""
    profiles = getattr(getattr(conn, 'ext', None), 'offered_qos_profiles', None) or []
    names = {getattr(getattr(q, 'durability', None), 'name', '').lower() for q in profiles}
    names.discard('')
    return names.pop() if len(names) == 1 else ','.join(sorted(names))


def robot_model_topics(d: BagData) -> dict:
    """What the bag holds for RViz/Foxglove: robot_description, /tf, /tf_static (counts, /tf rate)."""
    out = {}
    for rel, _ in TIMING_ONLY:
        t = sorted(d.log_times.get(rel) or [])
        entry = {'topic': d.timing_names.get(rel), 'count': len(t)}
        if len(t) >= 2 and t[-1] > t[0]:
            entry['rate_hz'] = (len(t) - 1) / ((t[-1] - t[0]) * 1e-9)
        if rel in d.durability:
            entry['durability'] = d.durability[rel]
        out[rel] = entry
    return out


def format_robot_model(r: dict) -> str:
    """One line: which of robot_description, /tf, /tf_static the bag has."""
    def part(rel, label):
        e = r.get(rel) or {}
        if not e.get('count'):
            return f'{label} absent'
        txt = f"{label} {e['count']} message{'s' if e['count'] != 1 else ''}"
        extra = []
        if e.get('rate_hz'):
            extra.append(f"{e['rate_hz']:.1f} Hz")
        if e.get('durability'):
            extra.append(e['durability'].replace('_', '-'))
        return txt + (f" ({', '.join(extra)})" if extra else '')
    return 'robot model: ' + ', '.join([part('robot_description', 'robot_description'), part('tf', '/tf'),
                                        part('tf_static', '/tf_static')])


class BagData:
    """Decoded messages of the topics the analysis needs, read in one pass."""

    def __init__(self, path, namespace: str = '/', time_source: str = 'header',
                 topics: list[tuple[str, str]] | None = None, extra_topics: bool = False):
        if time_source not in ('header', 'log'):
            raise ValueError(f"time_source must be 'header' or 'log', got {time_source!r}")
        self.location = bagio.locate_bag(path)
        self.path = self.location.bag
        self.run_dir = self.location.run_dir
        self.custom_data = bagio.bag_custom_data(self.path)
        reader = bagio.open_reader(self.path)
        try:
            self.available = {c.topic: c.msgtype for c in reader.connections}
            self.counts: dict[str, int] = {}
            for c in reader.connections:
                self.counts[c.topic] = self.counts.get(c.topic, 0) + c.msgcount
            self.start_ns = reader.start_time
            self.end_ns = reader.end_time
            self.storage = ','.join(sorted({p.suffix.lstrip('.') for p in self.path.iterdir()
                                            if p.suffix in bagio.STORAGE_SUFFIXES}))
            wanted = topics or [T_ODOM, T_ENERGY, T_PRESSURE, T_FLOW, T_GAIT, T_LIMB]
            self.names: dict[str, str | None] = {
                rel: resolve_topic(self.available, rel, typ, namespace) for rel, typ in wanted}
            self.timing_names = {rel: resolve_topic(self.available, rel, typ, namespace) for rel, typ in TIMING_ONLY}
            timing = {v: k for k, v in self.timing_names.items() if v}
            #: relative name -> log times [ns] of the TIMING_ONLY topics; their durability as recorded
            self.log_times: dict[str, list[int]] = {rel: [] for rel, _ in TIMING_ONLY}
            self.durability: dict[str, str] = {}
            for c in reader.connections:
                if c.topic in timing:
                    self.durability[timing[c.topic]] = _durability(c)
            sel = {n for n in self.names.values() if n}
            conns = [c for c in reader.connections if c.topic in sel or c.topic in timing]
            self.msgs: dict[str, list] = {rel: [] for rel, _ in wanted}
            back = {v: k for k, v in self.names.items() if v}
            self.undecodable: dict[str, str] = {}
            for conn, log_ns, raw in reader.messages(connections=conns):
                if conn.topic in timing:
                    self.log_times[timing[conn.topic]].append(log_ns)
                    if conn.topic not in back:
                        continue
                rel = back[conn.topic]
                try:
                    m = reader.deserialize(raw, conn.msgtype)
                except Exception as exc:  # noqa: BLE001 - a bad record must not stop the analysis
                    self.undecodable.setdefault(conn.topic, str(exc))
                    continue
                self.msgs[rel].append((_stamp(m, log_ns, time_source), log_ns, m))
        finally:
            reader.close()

    def has(self, rel: str) -> bool:
        return bool(self.msgs.get(rel))


def _finite_or_none(v):
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def fold_gait_commands(cmds) -> dict | None:
    """Effective gait settings after applying GaitCommand messages in order."""
    if not cmds:
        return None
    eff: dict = {}
    for _, _, m in cmds:
        eff['gait'] = GAIT_NAMES.get(int(m.gait), f'unknown({int(m.gait)})')
        for f in ('frequency_hz', 'stride_radius_m', 'duty_cycle', 'x_d_m', 'delta_t_s'):
            v = float(getattr(m, f))
            if math.isfinite(v) and v > 0:
                eff[f] = v
        for f in ('turn_radius_m', 'omega_d_rad'):
            v = float(getattr(m, f))
            if math.isfinite(v):
                eff[f] = v
    eff['commands'] = len(cmds)
    return eff


#: GaitParams fields a run's gait parameters are read from (gait_command or bag metadata)
PARAM_FIELDS = ('gait', 'frequency_hz', 'stride_radius_m', 'duty_cycle', 'x_d_m', 'delta_t_s',
                'turn_radius_m', 'omega_d_rad', 'heel_offset_m')


def gait_parameters(gait: dict) -> dict | None:
    """The gait parameters the run was commanded with, and where they come from.

    The folded ``gait_command`` messages when there are any, else the
    ``soft_quad.<field>`` entries of the bag metadata (``scripts/run.sh``
    records the gait generator's effective parameters there). These are
    parameters (D, f, ...), not measurements; the measured figures are in
    ``gait['measured']``.
    """
    c = gait.get('commanded')
    if c:
        return {'source': 'gait_command', **{k: v for k, v in c.items() if k in PARAM_FIELDS}}
    md = gait.get('metadata') or {}
    out: dict = {}
    for k in PARAM_FIELDS:
        v = md.get(f'soft_quad.{k}')
        if v is None:
            continue
        if k == 'gait':
            out[k] = v
            continue
        try:
            out[k] = float(v)
        except ValueError:
            continue
    return {'source': 'bag metadata', **out} if out else None


def _commanded_turn_radius(gait: dict) -> float | None:
    """lambda of the run from its gait parameters (:func:`gait_parameters`); None = straight."""
    lam = (gait.get('parameters') or {}).get('turn_radius_m')
    return lam if lam is not None and math.isfinite(lam) and lam != 0 else None


def summarize(path, *, namespace: str = '/', time_source: str = 'header',
              body_length_m: float = C.BODY_LENGTH_M, mass_kg: float | None = None,
              p_ambient_pa: float = C.P_ATM_PA, pressure_is_gauge: bool = False,
              energy_source: str = 'auto', window_s: float = measures.VIDEO_FRAME_PERIOD_S) -> dict:
    """The summary of one bag as a JSON-serialisable dict (SI units unless a key says so).

    ``window_s``: the window of the peak measures (default the frame period of
    a 30 fps video); the 60 Hz figures are always given beside them.
    """
    for name, v in (('body_length_m', body_length_m), ('p_ambient_pa', p_ambient_pa), ('window_s', window_s)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f'{name} must be positive and finite, got {v}')
    if mass_kg is not None and not (math.isfinite(mass_kg) and mass_kg > 0):
        raise ValueError(f'mass_kg must be positive and finite, got {mass_kg}')
    if energy_source not in ('auto', 'energy', 'eq26'):
        raise ValueError(f"energy_source must be auto, energy or eq26, got {energy_source!r}")
    d = BagData(path, namespace, time_source)
    out: dict = {
        'bag': str(d.path),
        'run_dir': str(d.run_dir) if d.run_dir else None,
        'storage': d.storage,
        'bag_duration_s': max(0, d.end_ns - d.start_ns) * 1e-9 if d.counts else 0.0,
        'start_time_ns': int(d.start_ns) if d.counts else None,
        'topics': {n: {'type': d.available[n], 'count': d.counts[n]} for n in sorted(d.available)},
        'topics_used': {k: v for k, v in d.names.items() if v},
        'time_source': time_source,
        'robot_model': robot_model_topics(d),
        'warnings': [],
    }
    for t, err in d.undecodable.items():
        out['warnings'].append(f'{t}: some messages could not be decoded ({err})')

    # -- gait --------------------------------------------------------------------
    gait: dict = {'commanded': fold_gait_commands(d.msgs.get('gait_command')),
                  'metadata': {k: v for k, v in d.custom_data.items() if k.startswith('soft_quad.')
                               and not k.startswith('soft_quad.recorder.')}}
    gait['parameters'] = gait_parameters(gait)
    if d.has('limb_curves'):
        lc = d.msgs['limb_curves']
        ge = metrics.gait_from_limb_curves(
            [s for s, _, _ in lc], [m.phase for _, _, m in lc],
            np.array([np.asarray(m.stance, dtype=float) for _, _, m in lc]),
            [m.phi[4] for _, _, m in lc], [m.theta[4] for _, _, m in lc])
        gait['measured'] = {k: _finite_or_none(v) if k != 'samples' else v
                            for k, v in asdict(ge).items()}
    out['gait'] = gait

    # -- motion ----------------------------------------------------------------
    motion = None
    if d.has('odom'):
        od = d.msgs['odom']
        t = np.array([s for s, _, _ in od])
        x = np.array([m.pose.pose.position.x for _, _, m in od])
        y = np.array([m.pose.pose.position.y for _, _, m in od])
        q = np.array([[m.pose.pose.orientation.x, m.pose.pose.orientation.y,
                       m.pose.pose.orientation.z, m.pose.pose.orientation.w] for _, _, m in od])
        yaw = metrics.yaw_from_quaternion(*q.T)
        try:
            rm = measures.measure_run(t, x, y, yaw, turn_radius_m=_commanded_turn_radius(gait),
                                      window_s=window_s, body_length_m=body_length_m)
            motion = rm.to_dict()
            motion['point'] = 'base_link (odom)'
            z = np.array([m.pose.pose.position.z for _, _, m in od])
            ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(z)
            if ok.any():
                # 3-D ends of the run (progress up a slope, height gained: measures.slope_progress): the mean
                # base_link position over the first and the last second, so that the gait's bobbing (several
                # cm at base_link) averages out
                tt, p3 = t[ok], np.column_stack([x, y, z])[ok]
                first, last = p3[tt <= tt[0] + 1.0].mean(axis=0), p3[tt >= tt[-1] - 1.0].mean(axis=0)
                motion['start_xyz_m'] = [float(v) for v in first]
                motion['end_xyz_m'] = [float(v) for v in last]
                motion['height_gained_m'] = float(last[2] - first[2])
            motion['turn_direction'] = ('straight' if rm.turn_radius_achieved_m is None else
                                        'left' if rm.yaw_change_rad > 0 else 'right')
            out['warnings'] += [f'motion: {n}' for n in rm.notes]
        except measures.MeasureError as exc:
            out['warnings'].append(f'motion: {exc}')
    else:
        out['warnings'].append('motion: no odom topic in the bag')
    out['motion'] = motion

    # -- energy ------------------------------------------------------------------
    energy: dict = {}
    e_topic = e_eq26 = e_eq26_window = None
    window = None
    conv = ''
    m_used = mass_kg
    bag_t0 = min((v[0][0] for v in d.msgs.values() if v), default=None)
    if d.has('energy'):
        em = d.msgs['energy']
        conv = em[-1][2].convention
        if m_used is None and em[-1][2].mass > 0 and math.isfinite(em[-1][2].mass):
            m_used = float(em[-1][2].mass)
        t_e0, el0 = em[0][0], float(em[0][2].elapsed)
        # the counter was reset inside the recording when the time it had integrated by its
        # first message fits in the bag before that message: then that first value counts too
        started_in_bag = (bag_t0 is not None and math.isfinite(el0)
                          and el0 <= (t_e0 - bag_t0) + COUNTER_START_TOLERANCE_S)
        try:
            e_topic = metrics.energy_from_counter([s for s, _, _ in em], [m.energy for _, _, m in em],
                                                  [m.power for _, _, m in em], conv,
                                                  start_s=bag_t0 if started_in_bag else None)
            window = (bag_t0 if started_in_bag else t_e0, em[-1][0])
        except metrics.MetricsError as exc:
            out['warnings'].append(f'energy topic: {exc}')
    if d.has('supply/pressure') and d.has('supply/flow'):
        pr, fl = d.msgs['supply/pressure'], d.msgs['supply/flow']
        p = np.array([m.fluid_pressure for _, _, m in pr])
        pg = p if pressure_is_gauge else metrics.gauge_from_absolute(p, p_ambient_pa)
        args = ([s for s, _, _ in pr], pg, [s for s, _, _ in fl], [m.flow for _, _, m in fl])
        try:
            e_eq26 = metrics.energy_eq26(*args)
        except metrics.MetricsError as exc:
            out['warnings'].append(f'eq. (26): {exc}')
        if window is not None:
            try:
                e_eq26_window = metrics.energy_eq26(*args, window=window)
            except metrics.MetricsError:
                e_eq26_window = None
    if m_used is None:
        m_used = C.ROBOT_MASS_KG
    if energy_source == 'energy':
        primary = e_topic
    elif energy_source == 'eq26':
        primary = e_eq26
    else:
        primary = e_topic if (e_topic is not None and conv == 'gauge') else (e_eq26 or e_topic)
    if primary is not None:
        dist = motion['path_length_m'] if motion else 0.0
        energy = {
            'source': primary.source, 'convention': primary.convention,
            'energy_j': primary.energy_j, 'mean_power_w': primary.mean_power_w,
            'duration_s': primary.duration_s, 'mass_kg': m_used,
            'cost_of_transport': metrics.cost_of_transport(primary.energy_j, m_used, dist),
            'energy_topic_j': e_topic.energy_j if e_topic else None,
            'energy_topic_convention': conv or None,
            'energy_topic_window_s': list(window) if window else None,
            'energy_eq26_j': e_eq26.energy_j if e_eq26 else None,
            'energy_eq26_window_s': [float(e_eq26.t[0]), float(e_eq26.t[-1])] if e_eq26 else None,
            'energy_eq26_same_window_j': e_eq26_window.energy_j if e_eq26_window else None,
            'p_ambient_pa': None if pressure_is_gauge else p_ambient_pa,
        }
        if e_topic is not None and e_eq26_window is not None and conv == 'gauge':
            diff = e_topic.energy_j - e_eq26_window.energy_j
            rel = abs(diff) / max(abs(e_eq26_window.energy_j), 1e-12)
            energy['topic_minus_eq26_same_window_j'] = diff
            if rel > ENERGY_AGREEMENT_REL:
                last = d.msgs['energy'][-1][2]
                out['warnings'].append(
                    f'energy: the energy monitor and the bag disagree by {diff:+.2f} J '
                    f'({100 * rel:.1f} %) over the same window: the monitor integrates the samples it '
                    f'received on its own clock (gaps {last.gaps}, out of order {last.out_of_order}); '
                    f'check that supply/flow and supply/pressure carry the stamps of the time they '
                    f'describe')
        if primary.convention not in ('gauge', ''):
            out['warnings'].append(f'energy uses the {primary.convention!r} convention, not gauge')
    else:
        out['warnings'].append('energy: neither an energy topic nor supply/pressure + supply/flow')
    out['energy'] = energy or None
    out['duration_s'] = (motion['duration_s'] if motion else
                         energy.get('duration_s') if energy else out['bag_duration_s'])
    rec = {}
    for k, v in d.custom_data.items():
        if k.startswith('soft_quad.recorder.'):
            try:
                rec[k[len('soft_quad.recorder.'):]] = json.loads(v)
            except ValueError:
                rec[k[len('soft_quad.recorder.'):]] = v
    if rec:
        out['recorder'] = rec
    return out


def _fmt(v, spec='.3f', unit=''):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return 'n/a'
    if isinstance(v, float):
        return f'{v:{spec}}{unit}'
    return f'{v}{unit}'


def _cm(v_mps) -> str:
    """A speed in m/s printed in cm/s."""
    return 'n/a' if v_mps is None or not math.isfinite(v_mps) else f'{100.0 * v_mps:.2f} cm/s'


#: how gait parameters are printed: field -> (symbol, unit, scale from SI)
PARAM_LABELS = {
    'frequency_hz': ('f', 'Hz', 1.0), 'stride_radius_m': ('rho', 'cm', 100.0),
    'duty_cycle': ('D', '', 1.0), 'x_d_m': ('x_d', 'cm', 100.0), 'delta_t_s': ('delta_t', 's', 1.0),
    'turn_radius_m': ('lambda', 'cm', 100.0), 'omega_d_rad': ('omega_d', 'rad', 1.0),
    'heel_offset_m': ('d', 'cm', 100.0),
}


def format_gait_parameters(p: dict) -> str:
    """``gait=trot, f = 0.8 Hz, rho = 6 cm, D = 0.2, ...`` (parameters, with units)."""
    parts = [f"gait={p['gait']}"] if p.get('gait') else []
    for k, (sym, unit, scale) in PARAM_LABELS.items():
        v = p.get(k)
        if v is None:
            continue
        parts.append(f'{sym} = {v * scale:.4g}' + (f' {unit}' if unit else ''))
    return ', '.join(parts)


def format_recorder(rec: dict) -> str:
    """One line from the recorder's counters (per-topic detail only where something went wrong)."""
    def total(key):
        v = rec.get(key)
        return sum(v.values()) if isinstance(v, dict) else None
    rx, wr, lost, err = total('received'), total('written'), total('lost'), total('write_errors')
    topics = len(rec['received']) if isinstance(rec.get('received'), dict) else None
    parts = []
    if wr is not None:
        parts.append(f'{wr} of {_fmt(rx)} messages written' + (f' on {topics} topics' if topics else ''))
    parts += [f'{_fmt(lost)} lost', f'{_fmt(err)} write errors']
    for key, what in (('lost', 'lost'), ('write_errors', 'write errors')):
        v = rec.get(key)
        if isinstance(v, dict) and any(v.values()):
            parts.append(f'{what}: ' + ', '.join(f'{t} {n}' for t, n in sorted(v.items()) if n))
    sk = rec.get('skipped')
    if isinstance(sk, dict) and sk:
        parts.append('not recorded: ' + ', '.join(f'{t} ({why})' for t, why in sorted(sk.items())))
    return ', '.join(parts)


def _window(w) -> str:
    return f'{w[0]:.2f}-{w[1]:.2f} s' if w else '?'


def format_energy(e: dict) -> list[str]:
    """The energy lines: the figure used, then each source and what it is."""
    topic = e.get('energy_topic_j')
    eq26 = e.get('energy_eq26_j')
    which = ('the energy monitor (EnergyState.energy)' if e['source'].startswith('energy')
             else "eq. (26) recomputed from the bag's supply/pressure x supply/flow")
    lines = [f"energy: {e['energy_j']:.2f} J, eq. (26) in the {e['convention'] or '?'} convention, "
             f"from {which}; used for power and CoT"]
    if topic is not None:
        lines.append(f"  energy monitor (EnergyState.energy, eq. 26 integrated online by "
                     f"energy_monitor, {e.get('energy_topic_convention') or '?'}): {topic:.2f} J over "
                     f"{_window(e.get('energy_topic_window_s'))}")
    if eq26 is not None:
        same = e.get('energy_eq26_same_window_j')
        txt = "  eq. (26) recomputed from the bag's supply/pressure x supply/flow (gauge): "
        if same is not None and topic is not None:
            diff = e.get('topic_minus_eq26_same_window_j')
            txt += (f'{same:.2f} J over the same window (monitor - bag {_fmt(diff, "+.2f", " J")}), '
                    f"{eq26:.2f} J over all of the bag's samples ({_window(e.get('energy_eq26_window_s'))})")
        else:
            txt += f"{eq26:.2f} J over {_window(e.get('energy_eq26_window_s'))}"
        lines.append(txt)
    return lines


def format_summary(s: dict) -> str:
    """Human-readable text of :func:`summarize`'s result."""
    head = (f"run: {s['run_dir']}  (bag {s['bag']}" if s.get('run_dir') else f"bag: {s['bag']}  (")
    sep = ', ' if s.get('run_dir') else ''
    lines = [head + f"{sep}storage {s['storage']}, {s['bag_duration_s']:.2f} s, "
             f"{sum(t['count'] for t in s['topics'].values())} messages on {len(s['topics'])} topics)"]
    m = s.get('motion')
    lines.append(f"duration: {_fmt(s.get('duration_s'), '.2f', ' s')}")
    if m:
        W = m['window_s']
        lines += [
            f"peak speed ({1.0 / W:.3g} fps window, {W * 1e3:.1f} ms): {_cm(m['peak_speed_mps'])} = "
            f"{_fmt(m['peak_speed_bl_per_s'], '.3f')} body lengths/s; 60 Hz window: "
            f"{_cm(m['peak_speed_60hz_mps'])} = {_fmt(m['peak_speed_60hz_bl_per_s'], '.3f')} body lengths/s "
            f"(L = {m['body_length_m']:.2f} m)",
            f"net speed (along the initial heading): {_cm(m['net_speed_mps'])} = "
            f"{_fmt(m['net_speed_bl_per_s'], '.3f')} body lengths/s "
            f"(net displacement {m['net_displacement_m']:.3f} m)",
            f"path-length speed (path traced at {1.0 / W:.3g} fps): {_cm(m['path_length_speed_mps'])} "
            f"(path {m['path_length_m']:.3f} m)",
            f"yaw rate: mean {m['mean_yaw_rate_radps']:+.4f} rad/s, peak |rate| "
            f"{_fmt(m['peak_yaw_rate_radps'], '.4f', ' rad/s')} (total yaw {m['yaw_change_rad']:+.3f} rad, "
            f"{m['turn_direction']})",
            f"turn radius: achieved {_fmt(m['turn_radius_achieved_m'], '+.3f', ' m')}, "
            f"commanded {_fmt(m['turn_radius_commanded_m'], '+.3f', ' m')}",
            f"angular speed per turn radius (commanded lambda): peak "
            f"{_fmt(m['peak_angular_speed_per_turn_radius'], '.3f', ' rad/(m s)')} (60 Hz window "
            f"{_fmt(m['peak_angular_speed_per_turn_radius_60hz'], '.3f')}), mean "
            f"{_fmt(m['mean_angular_speed_per_turn_radius'], '.3f')}",
            f"measured point: {m['point']}, {m['samples']} samples, median interval "
            f"{m['sample_interval_s'] * 1e3:.1f} ms (largest gap {m['max_sample_gap_s'] * 1e3:.1f} ms)",
        ]
    e = s.get('energy')
    if e:
        lines += format_energy(e)
        lines += [
            f"mean power: {e['mean_power_w']:.3f} W over {e['duration_s']:.2f} s",
            f"cost of transport: {_fmt(e['cost_of_transport'], '.3f')} (m = {e['mass_kg']:.3f} kg)",
        ]
    g = s.get('gait') or {}
    if g.get('parameters'):
        p = g['parameters']
        lines.append(f"gait parameters (commanded, from {p['source']}): {format_gait_parameters(p)}")
    if g.get('measured'):
        c = g['measured']
        lines.append(f"gait measured (limb_curves): frequency {_fmt(c.get('frequency_hz'), '.3f', ' Hz')}, "
                     f"duty factor {_fmt(c.get('duty_factor'), '.3f')} (stance fraction; a trot's is "
                     f"D + delta_t f), body bend phi_B {_fmt(c.get('body_phi_mean_rad'), '.3f', ' rad')} "
                     f"(mean), {c.get('samples')} samples")
    other = {k: v for k, v in (g.get('metadata') or {}).items()
             if k[len('soft_quad.'):] not in PARAM_FIELDS}
    if other:
        lines.append('bag metadata: ' + ', '.join(f'{k[len("soft_quad."):]}={v}' for k, v in other.items()))
    if s.get('robot_model'):
        lines.append(format_robot_model(s['robot_model']))
    if s.get('recorder'):
        lines.append('recorder: ' + format_recorder(s['recorder']))
    for w in s.get('warnings', []):
        lines.append(f'warning: {w}')
    return '\n'.join(lines)


def run_label(s: dict) -> str:
    """A run's name: its ``soft_quad.label`` metadata, else its run folder, else its bag folder."""
    g = s.get('gait') or {}
    md = g.get('metadata') or {}
    if md.get('soft_quad.label'):
        return md['soft_quad.label']
    if s.get('run_dir'):
        return Path(s['run_dir']).name
    return Path(s['bag']).name


def compare(summaries: list[dict], baseline: int = 0, per_distance: bool = False) -> dict:
    """Runs side by side and each run's eq. (27) saving against ``summaries[baseline]``.

    ``per_distance`` compares energy per metre travelled (E/d) instead of E,
    for runs that did not cover the same distance (the paper's runs all cover
    3.0 m, so eq. (27) on E is the default).
    """
    if not summaries:
        raise ValueError('nothing to compare')
    if not 0 <= baseline < len(summaries):
        raise ValueError(f'baseline index {baseline} out of range 0..{len(summaries) - 1}')

    def figure(s):
        e = (s.get('energy') or {}).get('energy_j')
        if e is None:
            return None
        if per_distance:
            d = (s.get('motion') or {}).get('path_length_m') or 0.0
            return e / d if d > 0 else None
        return e

    base = figure(summaries[baseline])
    names = [run_label(s) for s in summaries]
    # two runs of one name: add their index (what --baseline takes)
    labels = [f'{n} [{i}]' if names.count(n) > 1 else n for i, n in enumerate(names)]
    rows = []
    for i, s in enumerate(summaries):
        m, e, g = s.get('motion') or {}, s.get('energy') or {}, s.get('gait') or {}
        par = g.get('parameters') or {}
        meas = g.get('measured') or {}
        f = figure(s)
        saving = None
        if base is not None and f is not None and base != 0:
            saving = metrics.energy_saving_percent(base, f)
        rows.append({
            'run': labels[i], 'bag': s['bag'], 'run_dir': s.get('run_dir'), 'baseline': i == baseline,
            'gait': par.get('gait') or g.get('metadata', {}).get('soft_quad.gait'),
            'frequency_hz': par.get('frequency_hz'),
            'duty_cycle': par.get('duty_cycle'),
            'frequency_measured_hz': meas.get('frequency_hz'),
            'duty_factor_measured': meas.get('duty_factor'),
            'duration_s': s.get('duration_s'),
            'peak_speed_mps': m.get('peak_speed_mps'), 'peak_speed_bl_per_s': m.get('peak_speed_bl_per_s'),
            'peak_speed_60hz_mps': m.get('peak_speed_60hz_mps'), 'window_s': m.get('window_s'),
            'net_speed_mps': m.get('net_speed_mps'), 'net_speed_bl_per_s': m.get('net_speed_bl_per_s'),
            'path_length_speed_mps': m.get('path_length_speed_mps'), 'path_length_m': m.get('path_length_m'),
            'mean_yaw_rate_radps': m.get('mean_yaw_rate_radps'),
            'turn_radius_achieved_m': m.get('turn_radius_achieved_m'),
            'peak_angular_speed_per_turn_radius': m.get('peak_angular_speed_per_turn_radius'),
            'energy_j': e.get('energy_j'), 'energy_convention': e.get('convention'),
            'mean_power_w': e.get('mean_power_w'), 'cost_of_transport': e.get('cost_of_transport'),
            'energy_per_m_jpm': (e['energy_j'] / m['path_length_m']
                                 if e.get('energy_j') is not None and m.get('path_length_m') else None),
            'energy_saving_percent': saving,
        })
    convs = {r['energy_convention'] for r in rows if r['energy_convention']}
    warnings = [f'runs use different energy conventions: {sorted(convs)}'] if len(convs) > 1 else []
    if base is None:
        warnings.append('baseline has no energy figure: no savings')
    return {'baseline': baseline, 'per_distance': per_distance,
            'saving_definition': 'eq. (27): (E_baseline - E_run) / E_baseline * 100'
                                 + (' on E/d' if per_distance else ''),
            'runs': rows, 'warnings': warnings}


def _cmps(row: dict, key: str):
    """row[key], or for a ``*_cmps`` key the m/s figure of the same name in cm/s."""
    if key.endswith('_cmps') and key not in row:
        v = row.get(key[:-len('_cmps')] + '_mps')
        return None if v is None else 100.0 * v
    return row.get(key)


def format_compare(c: dict) -> str:
    cols = [('run', 'run', 's'), ('gait', 'gait', 's'), ('f [Hz] (param)', 'frequency_hz', '.2f'),
            ('D (param)', 'duty_cycle', '.2f'), ('duty factor (measured)', 'duty_factor_measured', '.2f'),
            ('t[s]', 'duration_s', '.1f'),
            ('peak v[cm/s]', 'peak_speed_cmps', '.1f'), ('peak[BL/s]', 'peak_speed_bl_per_s', '.2f'),
            ('net v[cm/s]', 'net_speed_cmps', '.2f'), ('net[BL/s]', 'net_speed_bl_per_s', '.3f'),
            ('path v[cm/s]', 'path_length_speed_cmps', '.2f'), ('path[m]', 'path_length_m', '.2f'),
            ('E[J]', 'energy_j', '.1f'), ('P[W]', 'mean_power_w', '.2f'),
            ('CoT', 'cost_of_transport', '.3f'), ('E/d[J/m]', 'energy_per_m_jpm', '.1f'),
            ('saving[%]', 'energy_saving_percent', '.1f')]
    table = [[h for h, _, _ in cols]]
    for r in c['runs']:
        row = []
        for _, k, spec in cols:
            v = _cmps(r, k)
            row.append('n/a' if v is None else (format(v, spec) if not isinstance(v, str) else v))
        if r['baseline']:
            row[-1] = 'baseline'
        table.append(row)
    w = [max(len(r[i]) for r in table) for i in range(len(cols))]
    lines = ['  '.join(cell.ljust(w[i]) if i < 2 else cell.rjust(w[i]) for i, cell in enumerate(r))
             for r in table]
    lines.append("param: the gait parameter commanded (gait_command or bag metadata); duty factor "
                 "(measured): stance fraction from limb_curves (a trot's is D + delta_t f, eq. 20)")
    ws = sorted({r['window_s'] for r in c['runs'] if r.get('window_s')})
    lines.append('measured from odom (soft_quad_core.measures): peak v: peak speed over a '
                 + ' / '.join(f'{w * 1e3:.1f} ms' for w in ws)
                 + ' window; net v: along the initial heading; path v: path traced at the window '
                 'period / duration; E: eq. (26), the energy used (see summary)')
    lines.append(f"energy saving: {c['saving_definition']}")
    lines += [f'warning: {x}' for x in c['warnings']]
    return '\n'.join(lines)


def _sanitize(o):
    if isinstance(o, dict):
        return {k: _sanitize(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_sanitize(v) for v in o]
    if isinstance(o, (float, np.floating)):
        return float(o) if math.isfinite(o) else None
    return o


def to_json(obj) -> str:
    """Strict JSON (non-finite numbers become null)."""
    obj = _sanitize(obj)

    def default(o):
        if isinstance(o, (np.floating, np.integer)):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
        if isinstance(o, Path):
            return str(o)
        raise TypeError(type(o))
    return json.dumps(obj, indent=2, default=default, allow_nan=False)
