"""Analysis core and CLI on synthetic bags with known answers (no ROS graph needed)."""
import json
import math
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import an_synth as S  # noqa: E402

from soft_quad_analysis import bagio, metrics, msgdefs
from soft_quad_analysis import summary as SM
from soft_quad_analysis.cli import main as cli_main
from soft_quad_core import measures

M, G = 0.85, 9.80665


@pytest.fixture(scope='module')
def ts():
    return S.store()


@pytest.fixture(scope='module')
def straight_bag(tmp_path_factory, ts):
    p = tmp_path_factory.mktemp('b') / 'straight'
    s = S.straight_run(ts)
    s['gait_command'] = [(0.0, S.gait_msg(ts, 1, f=0.8, rho=0.06, duty=0.2, xd=0.1, dt=0.42)),
                         (5.0, S.gait_msg(ts, 1, f=0.0, duty=0.0))]  # 0 = keep
    s['limb_curves'] = [(t, S.limb_msg(ts, t, (0.8 * t) % 1.0, [((0.8 * t) % 1.0) < 0.2] * 4))
                        for t in np.arange(0, 10, 0.01)]
    return S.write_bag(p, s, custom_data={'soft_quad.label': 'trot_opt', 'soft_quad.terrain': 'flat'})


def test_constant_velocity_speed_energy_cot(straight_bag):
    s = SM.summarize(straight_bag)
    m = s['motion']
    # constant velocity: every speed measure is 0.4 m/s (soft_quad_core.measures)
    assert m['peak_speed_mps'] == pytest.approx(0.4, rel=1e-9)
    assert m['peak_speed_bl_per_s'] == pytest.approx(0.4 / 0.32, rel=1e-9)
    assert m['net_speed_mps'] == pytest.approx(0.4, rel=1e-9)
    assert m['path_length_speed_mps'] == pytest.approx(0.4, rel=1e-9)
    assert m['path_length_m'] == pytest.approx(4.0, rel=1e-9)
    assert m['point'] == 'base_link (odom)' and m['window_s'] == pytest.approx(1 / 30)
    # 50 Hz odometry cannot resolve a 60 Hz window: no figure, and a warning that says so
    assert m['peak_speed_60hz_mps'] is None
    assert any('1/60 s' in w and 'resolve' in w for w in s['warnings'])
    assert m['mean_yaw_rate_radps'] == pytest.approx(0.0, abs=1e-12)
    assert m['turn_direction'] == 'straight' and m['turn_radius_achieved_m'] is None
    assert s['duration_s'] == pytest.approx(10.0)
    e = s['energy']
    # eq. (26), gauge: 325 kPa x 1e-4 m^3/s x 10 s
    assert e['source'].startswith('supply') and e['convention'] == 'gauge'
    assert e['energy_j'] == pytest.approx(325.0, rel=1e-9)
    assert e['mean_power_w'] == pytest.approx(32.5, rel=1e-9)
    assert e['cost_of_transport'] == pytest.approx(325.0 / (M * G * 4.0), rel=1e-9)
    g = s['gait']
    assert g['commanded']['gait'] == 'trot' and g['commanded']['frequency_hz'] == 0.8
    assert g['commanded']['duty_cycle'] == 0.2 and g['commanded']['commands'] == 2
    assert g['measured']['frequency_hz'] == pytest.approx(0.8, rel=1e-3)
    assert g['measured']['duty_factor'] == pytest.approx(0.2, abs=0.01)
    assert g['parameters']['source'] == 'gait_command' and g['parameters']['duty_cycle'] == 0.2
    assert g['metadata'] == {'soft_quad.label': 'trot_opt', 'soft_quad.terrain': 'flat'}
    txt = SM.format_summary(s)
    assert 'peak speed (30 fps window, 33.3 ms): 40.00 cm/s = 1.250 body lengths/s' in txt
    assert 'net speed (along the initial heading): 40.00 cm/s' in txt
    assert 'path-length speed' in txt and '325.00 J' in txt


def test_energy_topic_preferred_and_reset(tmp_path, ts):
    s = S.straight_run(ts, with_energy_topic=True)
    # the monitor is reset at t = 5 s: counter restarts from 0
    s['energy'] = [(t, S.energy_msg(ts, t, 32.5 * (t if t < 5 else t - 5.0), 32.5)) for t, _ in s['energy']]
    r = SM.summarize(S.write_bag(tmp_path / 'e', s))
    assert r['energy']['source'] == 'energy (EnergyState)'
    assert r['energy']['energy_j'] == pytest.approx(325.0 - 32.5 * 0.02, rel=1e-9)  # one step lost at reset
    assert r['energy']['energy_eq26_j'] == pytest.approx(325.0, rel=1e-9)
    r2 = SM.summarize(tmp_path / 'e', energy_source='eq26')
    assert r2['energy']['energy_j'] == pytest.approx(325.0, rel=1e-9)


def test_energy_topic_non_gauge_falls_back_to_eq26(tmp_path, ts):
    s = S.straight_run(ts, with_energy_topic=True)
    s['energy'] = [(t, S.energy_msg(ts, t, 99.0 * t, 99.0, conv='absolute')) for t, _ in s['energy']]
    r = SM.summarize(S.write_bag(tmp_path / 'e', s))
    assert r['energy']['convention'] == 'gauge' and r['energy']['energy_j'] == pytest.approx(325.0)
    assert r['energy']['energy_topic_convention'] == 'absolute'


@pytest.mark.parametrize('left', [True, False])
def test_circle_angular_speed_per_turn_radius(tmp_path, ts, left):
    R, v = 0.5, 0.4
    s = S.circle_run(ts, R, v, left=left)
    s['gait_command'] = [(0.0, S.gait_msg(ts, 1, f=0.8, lam=R if left else -R))]
    r = SM.summarize(S.write_bag(tmp_path / 'c', s))
    m = r['motion']
    w = v / R
    assert m['mean_yaw_rate_radps'] == pytest.approx(w if left else -w, rel=1e-6)
    assert m['peak_yaw_rate_radps'] == pytest.approx(w, rel=1e-6)
    assert m['turn_radius_achieved_m'] == pytest.approx(R if left else -R, rel=1e-3)  # 8 rad: path / yaw
    assert m['turn_radius_commanded_m'] == pytest.approx(R if left else -R)
    assert m['peak_angular_speed_per_turn_radius'] == pytest.approx(w / R, rel=1e-6)
    assert m['mean_angular_speed_per_turn_radius'] == pytest.approx(w / R, rel=1e-6)
    assert m['peak_speed_mps'] == pytest.approx(v, rel=1e-3)
    assert m['turn_direction'] == ('left' if left else 'right')
    assert r['energy'] is None and any('energy' in x for x in r['warnings'])


def test_peak_window_option(tmp_path, ts, capsys):
    """--peak-window-s changes the window of the peak measures (a surge shows it), nothing else."""
    s = S.straight_run(ts, hz=240.0)
    s['odom'] = [(t, S.odom_msg(ts, t, 0.1 * t + 0.015 * math.sin(2 * math.pi * 0.8 * t), 0.0, 0.0))
                 for t, _ in s['odom']]
    bag = S.write_bag(tmp_path / 'surge', s)
    peaks = {}
    for w in (1 / 60, 1 / 30, 0.1):
        assert cli_main(['summary', str(bag), '--json', '--peak-window-s', str(w)]) == 0
        m = json.loads(capsys.readouterr().out)['motion']
        peaks[w] = m['peak_speed_mps']
        assert m['net_speed_mps'] == pytest.approx(0.1, rel=1e-6)
        assert m['peak_speed_60hz_mps'] == pytest.approx(0.1 + 2 * 0.015 * 60 * math.sin(math.pi * 0.8 / 60),
                                                         rel=1e-4)
    assert peaks[1 / 60] > peaks[1 / 30] > peaks[0.1] > 0.1
    with pytest.raises(SystemExit):
        cli_main(['summary', str(bag), '--peak-window-s', '0'])


def test_table_vii_units_reading():
    # 2.36 rad/(m s) at lambda = 0.40 m is omega = 0.944 rad/s, i.e. v ~ 0.38 m/s: the speed scale
    assert measures.per_turn_radius(0.944, 0.40) == pytest.approx(2.36)
    assert measures.per_turn_radius(-0.944, -0.40) == pytest.approx(2.36)
    assert math.isnan(measures.per_turn_radius(1.0, 0.0))


def test_eq27_against_paper_tables():
    # Table VIII trotting_1 2.14 kJ vs Table IX crawling (0.5 Hz, omega_d = 0) 3.89 kJ -> 45.0 % (Table X)
    assert metrics.energy_saving_percent(3.89, 2.14) == pytest.approx(45.0, abs=0.05)
    assert metrics.energy_saving_percent(5.70, 2.14) == pytest.approx(62.5, abs=0.05)
    with pytest.raises(metrics.MetricsError):
        metrics.energy_saving_percent(0.0, 1.0)
    with pytest.raises(metrics.MetricsError):
        metrics.energy_saving_percent(float('nan'), 1.0)


def test_compare_cli_eq27(tmp_path, ts, capsys):
    # crawl: 3890 J baseline; trot: 2140 J (constant power over 10 s)
    crawl = S.write_bag(tmp_path / 'crawl', S.straight_run(ts, v=0.1, q=3890.0 / 325000.0 / 10.0),
                        custom_data={'soft_quad.label': 'crawl'})
    trot = S.write_bag(tmp_path / 'trot', S.straight_run(ts, v=0.4, q=2140.0 / 325000.0 / 10.0),
                       custom_data={'soft_quad.label': 'trot'})
    assert cli_main(['compare', str(trot), str(crawl), '--baseline', str(crawl), '--json']) == 0
    c = json.loads(capsys.readouterr().out)
    assert c['baseline'] == 1
    trow, crow = c['runs']
    assert crow['baseline'] and crow['energy_saving_percent'] == pytest.approx(0.0)
    assert trow['energy_saving_percent'] == pytest.approx(45.0, abs=0.05)
    assert trow['peak_speed_mps'] == pytest.approx(0.4) and crow['net_speed_mps'] == pytest.approx(0.1)
    assert cli_main(['compare', str(trot), str(crawl), '--baseline', '1']) == 0
    txt = capsys.readouterr().out
    assert 'baseline' in txt and '45.0' in txt and 'eq. (27)' in txt
    assert 'peak v[cm/s]' in txt and 'net v[cm/s]' in txt and 'along the initial heading' in txt
    # per distance: crawl 3890/1 J/m, trot 2140/4 J/m
    c2 = SM.compare([SM.summarize(trot), SM.summarize(crawl)], 1, per_distance=True)
    assert c2['runs'][0]['energy_saving_percent'] == pytest.approx((3890 - 535) / 3890 * 100, rel=1e-6)


def test_cost_of_transport_bad_input():
    with pytest.raises(metrics.MetricsError):
        metrics.cost_of_transport(1.0, float('nan'), 1.0)
    assert metrics.cost_of_transport(1.0, 1.0, 0.0) is None


def test_energy_eq26_interpolates_pressure():
    tq = np.linspace(0, 10, 101)
    tp = np.array([0.0, 10.0])
    e = metrics.energy_eq26(tp, [0.0, 200000.0], tq, np.full(101, 1e-4))  # linear ramp
    assert e.energy_j == pytest.approx(0.5 * 200000 * 1e-4 * 10, rel=1e-9)
    with pytest.raises(metrics.MetricsError):
        metrics.energy_eq26([], [], tq, tq)


def test_sqlite3_and_ros2bag_mcap_layouts(tmp_path, ts):
    s = S.straight_run(ts)
    a = SM.summarize(S.write_bag(tmp_path / 'sq', s, storage='sqlite3'))
    b = SM.summarize(S.write_mcap_like_ros2bag(tmp_path / 'r2', s))
    for r in (a, b):
        assert r['motion']['net_speed_mps'] == pytest.approx(0.4)
        assert r['energy']['energy_j'] == pytest.approx(325.0)
    assert a['storage'] == 'db3' and b['storage'] == 'mcap'


def test_export_csv(straight_bag, tmp_path):
    from soft_quad_analysis.export import export_bag
    files = export_bag(straight_bag, tmp_path / 'csv')
    assert set(files) == {'/odom', '/supply/pressure', '/supply/flow', '/gait_command', '/limb_curves'}
    import csv
    rows = list(csv.DictReader(open(files['/odom'])))
    assert len(rows) == 501
    assert float(rows[100]['pose.pose.position.x']) == pytest.approx(0.4 * 2.0)
    assert float(rows[100]['t_s']) == pytest.approx(2.0)  # from the bag's start
    assert not any('covariance' in k or k.startswith('__') for k in rows[0])
    lc = list(csv.DictReader(open(files['/limb_curves'])))
    assert lc[0]['stance.FR'] == 'True' and float(lc[0]['phi.B']) == 0.0
    assert float(lc[0]['theta.BR']) == pytest.approx(0.4)
    assert not any(k.startswith(('MODULE', 'NUM_', '__')) for k in lc[0])
    assert (tmp_path / 'csv' / 'supply__flow.csv').exists()
    full = export_bag(straight_bag, tmp_path / 'full', ['/odom', '/limb_curves'], full=True)
    assert 'pose.covariance.35' in next(csv.DictReader(open(full['/odom'])))
    assert next(csv.DictReader(open(full['/limb_curves'])))['MODULE_ORDER'] == 'FR,FL,BL,BR,B'


def test_plot_pngs(straight_bag, tmp_path):
    assert cli_main(['plot', str(straight_bag), '-o', str(tmp_path / 'p')]) == 0
    for name in ('path_xy.png', 'speed_power.png', 'limb_curves.png', 'pressures.png'):
        data = (tmp_path / 'p' / name).read_bytes()
        assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 5000


def test_plots_read_as_a_user_reads_them(tmp_path, ts, monkeypatch):
    """speed_power: mean-speed lines, the power axis clipped above a start-up spike (and the peak
    named); pressures: one panel per module, one colour per PMA, a flat supply in the title;
    every legend beside its axes, not over the data."""
    import matplotlib.figure

    figs = {}
    save = matplotlib.figure.Figure.savefig

    def keep(self, path, *a, **k):
        figs[os.path.basename(str(path))] = self
        return save(self, path, *a, **k)

    monkeypatch.setattr(matplotlib.figure.Figure, 'savefig', keep)
    s = S.straight_run(ts)
    # inflating from vented: 40x the walking flow for the first 0.3 s
    s['supply/flow'] = [(t, S.flow_msg(ts, t, 4e-3 if t < 0.3 else 1e-4)) for t, _ in s['supply/flow']]
    Pma = ts.types['soft_quad_msgs/msg/PmaPressures']
    s['pma_pressures'] = [(t, Pma(S.header(ts, t, 'pma'), np.array(
        [1e4 * (1 + i) * (1 + math.sin(t + j)) for j in range(5) for i in range(3)], dtype=float)))
        for t in np.arange(0, 10, 0.05)]
    s['limb_curves'] = [(t, S.limb_msg(ts, t, (0.8 * t) % 1.0, [((0.8 * t) % 1.0) < 0.2] * 4))
                        for t in np.arange(0, 10, 0.01)]
    bag = S.write_bag(tmp_path / 'spike', s)
    assert cli_main(['plot', str(bag), '-o', str(tmp_path / 'p')]) == 0
    sp = figs['speed_power.png']
    speed_ax, power_ax = sp.axes[:2]
    labels = [ln.get_label() for ln in speed_ax.lines]
    assert any(x.startswith('mean path-length speed 40.0 cm/s') for x in labels), labels
    assert any(x.startswith('net speed') for x in labels), labels
    steady_w = 325000.0 * 1e-4
    peak_w = 325000.0 * 4e-3
    top = power_ax.get_ylim()[1]
    assert steady_w < top < 0.2 * peak_w, (top, steady_w, peak_w)
    assert any('axis clipped' in t.get_text() and f'peak {peak_w:.0f} W' in t.get_text() for t in power_ax.texts)
    pr = figs['pressures.png']
    assert len(pr.axes) == 5                           # FR, FL, BL, BR, B; the flat supply is in the title
    assert 'supply 325 kPa gauge throughout' in pr.axes[0].get_title()
    for ax in pr.axes:
        colours = [ln.get_color() for ln in ax.lines]
        assert len(colours) == 3 and len(set(colours)) == 3, colours
    for name in ('speed_power.png', 'limb_curves.png', 'pressures.png'):
        fig = figs[name]
        fig.canvas.draw()
        legends = [(ax, ax.get_legend()) for ax in fig.axes if ax.get_legend() is not None]
        assert legends, name
        for ax, leg in legends:      # beside the axes: the legend's left edge right of the axes
            assert leg.get_window_extent().x0 >= ax.get_window_extent().x1 - 1, name


def test_cli_module_and_console_script(straight_bag, tmp_path):
    import sqtest
    out = subprocess.run([sys.executable, '-m', 'soft_quad_analysis', 'summary', str(straight_bag), '--json'],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)['motion']['peak_speed_mps'] == pytest.approx(0.4)
    exe = sqtest.ws_exe('soft_quad_analysis', 'soft_quad_analysis')
    out = subprocess.run([str(exe), 'summary', str(straight_bag)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and 'cm/s' in out.stdout, out.stderr


def test_cli_bad_input(tmp_path, capsys):
    assert cli_main(['summary', str(tmp_path / 'nope')]) == 1
    assert 'no such file or folder' in capsys.readouterr().err
    (tmp_path / 'empty').mkdir()
    assert cli_main(['summary', str(tmp_path / 'empty')]) == 1
    err = capsys.readouterr().err
    assert 'not a bag' in err and 'recover' not in err  # nothing to recover: no hint
    assert cli_main(['recover', str(tmp_path / 'empty')]) == 1
    assert 'not a bag' in capsys.readouterr().err
    (tmp_path / 'junk').mkdir()
    (tmp_path / 'junk' / 'metadata.yaml').write_text(': not yaml [')
    assert cli_main(['summary', str(tmp_path / 'junk')]) == 1
    for bad in (['summary', 'x', '--mass-kg', 'nan'], ['summary', 'x', '--body-length-m', '-1'],
                ['summary', 'x', '--p-ambient-pa', 'inf'], ['frobnicate']):
        with pytest.raises(SystemExit) as ei:
            cli_main(bad)
        assert ei.value.code == 2


def test_summary_tolerates_nan_messages(tmp_path, ts):
    s = S.straight_run(ts)
    s['odom'][10] = (s['odom'][10][0], S.odom_msg(ts, s['odom'][10][0], float('nan'), 0.0, 0.0))
    s['supply/flow'][3] = (s['supply/flow'][3][0], S.flow_msg(ts, s['supply/flow'][3][0], float('inf')))
    r = SM.summarize(S.write_bag(tmp_path / 'n', s))
    assert r['motion']['net_speed_mps'] == pytest.approx(0.4)
    assert r['motion']['peak_speed_mps'] == pytest.approx(0.4)
    assert r['energy']['energy_j'] == pytest.approx(325.0)
    json.loads(SM.to_json(r))  # strict JSON


def test_full_definition_format_and_hash():
    d = msgdefs.full_definition('soft_quad_msgs/msg/LimbCurves')
    assert d.startswith(msgdefs.msg_text('soft_quad_msgs/msg/LimbCurves'))
    assert ('=' * 80 + '\nMSG: std_msgs/msg/Header\n') in d
    assert ('=' * 80 + '\nMSG: builtin_interfaces/msg/Time\n') in d
    from rosbags.typesys import Stores, get_typestore
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    assert msgdefs.type_hash('nav_msgs/msg/Odometry') == jazzy.hash_rihs01('nav_msgs/msg/Odometry')
    types = bagio.split_full_definition(d, 'soft_quad_msgs/msg/LimbCurves')
    assert set(types) >= {'soft_quad_msgs/msg/LimbCurves', 'std_msgs/msg/Header', 'builtin_interfaces/msg/Time'}
    with pytest.raises(msgdefs.MsgDefError):
        msgdefs.msg_file('no_such_pkg/msg/Nope')
    with pytest.raises(msgdefs.MsgDefError):
        msgdefs.normalize_type('bad type')


def test_writer_chunk_bound_and_recover(tmp_path, ts):
    """Simulated crash: copy the files while the writer is open (what SIGKILL leaves)."""
    chunk = 8192
    w = bagio.BagWriter(tmp_path / 'live', chunk_size_bytes=chunk, fsync=False)
    c = w.add_topic('/odom', 'nav_msgs/msg/Odometry', [bagio.make_qos()])
    sizes = []
    for k in range(2000):
        data = ts.serialize_cdr(S.odom_msg(ts, k * 0.01, k * 0.001, 0.0, 0.0), 'nav_msgs/msg/Odometry')
        sizes.append(len(data))
        w.write(c, 10**9 + k * 10**7, data)
        if k == 999:
            w.flush()
    # the Python file buffer is not on disk either: flush only what close_chunk wrote
    w._writer.storage.bio.flush()
    shutil.copytree(tmp_path / 'live', tmp_path / 'crashed')
    w.close()
    assert not (tmp_path / 'crashed' / 'metadata.yaml').exists()
    with pytest.raises(bagio.BagError):
        bagio.open_reader(tmp_path / 'crashed')
    rep = bagio.recover_bag(tmp_path / 'crashed')
    assert rep.output == tmp_path / 'crashed-recovered'
    lost = 2000 - rep.messages
    rec_size = sizes[0] + 31  # message record overhead (opcode, length, channel, seq, 2 stamps)
    assert 0 <= lost <= chunk // sizes[0] + 1
    assert lost * rec_size <= chunk + rec_size
    r = bagio.open_reader(rep.output)
    ks = [round(r.deserialize(raw, cn.msgtype).pose.pose.position.x * 1000) for cn, _, raw in r.messages()]
    r.close()
    assert ks == list(range(rep.messages))  # a complete, ordered prefix
    with pytest.raises(bagio.BagError):
        bagio.recover_bag(tmp_path / 'crashed')  # output exists: refuse


def test_recover_cli(tmp_path, ts, capsys):
    w = bagio.BagWriter(tmp_path / 'k', chunk_size_bytes=4096, fsync=False)
    c = w.add_topic('/supply/flow', 'soft_quad_msgs/msg/SupplyFlow', [bagio.make_qos(reliable=False)])
    for k in range(300):
        w.write(c, 10**9 + k, ts.serialize_cdr(S.flow_msg(ts, k, 1e-5 * k), 'soft_quad_msgs/msg/SupplyFlow'))
    w.flush()
    shutil.copytree(tmp_path / 'k', tmp_path / 'k2')
    w.close()
    assert cli_main(['recover', str(tmp_path / 'k2'), '-o', str(tmp_path / 'fixed')]) == 0
    assert 'recovered 300 messages' in capsys.readouterr().out
    r = bagio.open_reader(tmp_path / 'fixed')
    conn = r.connections[0]
    assert conn.ext.offered_qos_profiles[0].reliability.name == 'BEST_EFFORT'
    assert conn.digest == msgdefs.type_hash('soft_quad_msgs/msg/SupplyFlow')
    r.close()


def _run_folder(tmp_path, ts, name, **kw):
    """The layout scripts/run.sh writes: <run>/bag/ beside summary.json and plots/."""
    run = tmp_path / name
    run.mkdir()
    S.write_bag(run / 'bag', S.straight_run(ts, **kw), custom_data=kw.pop('custom_data', None))
    (run / 'summary.json').write_text('{}')
    return run


def test_every_command_takes_a_run_folder(tmp_path, ts, capsys):
    a = _run_folder(tmp_path, ts, '20260101-120000')
    b = _run_folder(tmp_path, ts, '20260101-130000', v=0.2)
    for target in (a, a / 'bag', next((a / 'bag').glob('*.mcap'))):
        s = SM.summarize(target)
        assert s['motion']['net_speed_mps'] == pytest.approx(0.4)
        assert s['run_dir'] == str(a) and s['bag'] == str(a / 'bag')
    assert cli_main(['summary', str(a)]) == 0
    assert capsys.readouterr().out.startswith(f'run: {a}')
    # compare names each row after its run folder
    assert cli_main(['compare', str(a), str(b), '--json']) == 0
    rows = json.loads(capsys.readouterr().out)['runs']
    assert [r['run'] for r in rows] == ['20260101-120000', '20260101-130000']
    assert cli_main(['compare', str(a), str(a / 'bag'), '--json']) == 0
    assert [r['run'] for r in json.loads(capsys.readouterr().out)['runs']] == [
        '20260101-120000 [0]', '20260101-120000 [1]']
    # plot and export write into the run folder by default, as scripts/run.sh does
    assert cli_main(['plot', str(a / 'bag')]) == 0
    assert (a / 'plots' / 'speed_power.png').exists() and not (a / 'bag' / 'plots').exists()
    assert cli_main(['export', str(a)]) == 0
    assert (a / 'csv' / 'odom.csv').exists()
    # a complete bag: recover works on the run folder too, no hint needed
    assert cli_main(['recover', str(a), '-o', str(tmp_path / 'copy')]) == 0
    assert 'recovered' in capsys.readouterr().out


def test_crashed_run_folder_hints_recover(tmp_path, ts, capsys):
    run = _run_folder(tmp_path, ts, 'crashed')
    (run / 'bag' / 'metadata.yaml').unlink()  # what a killed recorder leaves
    assert cli_main(['summary', str(run)]) == 1
    err = capsys.readouterr().err
    assert 'no metadata.yaml' in err and f'soft_quad_analysis recover {run}' in err
    assert cli_main(['recover', str(run)]) == 0
    assert (run / 'bag-recovered' / 'metadata.yaml').exists()
    s = SM.summarize(run)  # the run folder now leads to the recovered bag
    assert s['bag'] == str(run / 'bag-recovered') and s['motion']['net_speed_mps'] == pytest.approx(0.4)


def test_compare_labels_parameters_and_measured_duty_factor(tmp_path, ts, capsys):
    # a trot with D = 0.2 and delta_t = 0.42 s at 0.8 Hz: each foot is in stance D + delta_t f
    s = S.straight_run(ts)
    duty = 0.2 + 0.42 * 0.8
    s['limb_curves'] = [(t, S.limb_msg(ts, t, (0.8 * t) % 1.0, [((0.8 * t) % 1.0) < duty] * 4))
                        for t in np.arange(0, 10, 0.01)]
    bag = S.write_bag(tmp_path / 'trot', s, custom_data={
        'soft_quad.gait': 'trot', 'soft_quad.duty_cycle': '0.2', 'soft_quad.frequency_hz': '0.8',
        'soft_quad.delta_t_s': '0.42', 'soft_quad.profile': 'trot'})
    r = SM.summarize(bag)
    assert r['gait']['parameters'] == {'source': 'bag metadata', 'gait': 'trot', 'duty_cycle': 0.2,
                                       'frequency_hz': 0.8, 'delta_t_s': 0.42}
    assert r['gait']['measured']['duty_factor'] == pytest.approx(duty, abs=0.01)
    txt = SM.format_summary(r)
    assert 'gait parameters (commanded, from bag metadata): gait=trot, f = 0.8 Hz, D = 0.2' in txt
    assert 'duty factor 0.53' in txt and 'bag metadata: profile=trot' in txt
    assert cli_main(['compare', str(bag)]) == 0
    head, row = capsys.readouterr().out.splitlines()[:2]
    assert 'D (param)' in head and 'duty factor (measured)' in head and '  D  ' not in head
    assert '0.20' in row and '0.54' in row


def test_energy_sources_named_and_compared_on_one_window(tmp_path, ts):
    # the monitor was reset at t = 0 and publishes from t = 0.1 s: its first value belongs to the run
    s = S.straight_run(ts, with_energy_topic=True)
    s['energy'] = [(t, S.energy_msg(ts, t, 32.5 * t, 32.5, elapsed=t)) for t, _ in s['energy'] if t >= 0.1]
    e = SM.summarize(S.write_bag(tmp_path / 'e', s))['energy']
    assert e['source'] == 'energy (EnergyState)'
    assert e['energy_j'] == pytest.approx(325.0, rel=1e-9)
    assert e['mean_power_w'] == pytest.approx(32.5, rel=1e-9)
    assert e['energy_topic_window_s'] == pytest.approx([1000.0, 1010.0])
    assert e['topic_minus_eq26_same_window_j'] == pytest.approx(0.0, abs=1e-9)
    # a monitor running before the bag started: only the increments inside the bag count
    s['energy'] = [(t, S.energy_msg(ts, t, 100.0 + 32.5 * t, 32.5, elapsed=5.0 + t)) for t, _ in s['energy']]
    r = SM.summarize(S.write_bag(tmp_path / 'e2', s))
    e = r['energy']
    assert e['energy_j'] == pytest.approx(32.5 * 9.9, rel=1e-9)
    assert e['energy_eq26_same_window_j'] == pytest.approx(32.5 * 9.9, rel=1e-9)
    assert e['energy_eq26_j'] == pytest.approx(325.0, rel=1e-9)
    txt = '\n'.join(SM.format_energy(e))
    assert 'energy monitor (EnergyState.energy' in txt and 'eq. (26) recomputed from the bag' in txt
    assert 'over the same window (monitor - bag +0.00 J)' in txt
    assert not any('disagree' in w for w in r['warnings'])
    # a monitor that counted 10 % more than the bag's samples say: named, with the figure
    s['energy'] = [(t, S.energy_msg(ts, t, 1.1 * 32.5 * t, 32.5, elapsed=t)) for t, _ in s['energy']]
    r = SM.summarize(S.write_bag(tmp_path / 'e3', s))
    assert any('disagree by +32.50 J (10.0 %)' in w for w in r['warnings']), r['warnings']


def test_recorder_line_is_readable():
    rec = {'received': {'/a': 10, '/b': 5}, 'written': {'/a': 10, '/b': 4},
           'lost': {'/a': 0, '/b': 2}, 'write_errors': {'/a': 0, '/b': 1},
           'skipped': {'/c': 'type not installed'}}
    assert SM.format_recorder(rec) == ('14 of 15 messages written on 2 topics, 2 lost, 1 write errors, '
                                       'lost: /b 2, write errors: /b 1, not recorded: /c (type not installed)')


def test_closed_pipe_is_not_an_error(straight_bag):
    import sqtest
    exe = sqtest.ws_exe('soft_quad_analysis', 'soft_quad_analysis')
    # `| true` closes the pipe before the summary is written, like `| head` on a long output
    p = subprocess.run(f'"{exe}" summary "{straight_bag}" --json | true; echo "rc=${{PIPESTATUS[0]}}"',
                       shell=True, executable='/bin/bash', capture_output=True, text=True, timeout=120)
    assert 'Broken pipe' not in p.stderr and 'Traceback' not in p.stderr, p.stderr
    assert p.stdout.strip() in ('rc=0', 'rc=141'), p.stdout  # 141: ended by SIGPIPE, as cat would be
