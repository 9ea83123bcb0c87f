"""Recorder throughput without loss, over real DDS (localhost, Fast DDS).

    source scripts/env.sh && python benchmarks/analysis_recorder_rate.py [--seconds 5]

For each (kind, rate) step a publisher process (tests/analysis/an_pub.py,
reliable, depth 1000) publishes for --seconds; the recorder records it; the
figures are published vs received vs written (from the bag's custom_data) and
the achieved rate. Prints one line per step. Default steps: SupplyFlow (small,
~60 B) at 1, 2, 5, 10 kHz and LimbCurves at 1 and 2 kHz. The publisher paces
with sleep(), so at high rates it may fall short of the nominal rate: the
"pub rate" column is what it achieved.
"""
import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
PUB = REPO / 'tests' / 'analysis' / 'an_pub.py'
REC = REPO / 'ws' / 'install' / 'soft_quad_analysis' / 'lib' / 'soft_quad_analysis' / 'recorder'


def step(kind, rate, seconds, domain, tmp):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    bag = Path(tmp) / f'{kind}_{rate}'
    rlog = open(Path(tmp) / f'{kind}_{rate}.rec.log', 'w')
    rec = subprocess.Popen([str(REC), '--ros-args', '-p', f'output:={bag}', '-p', 'discovery_period_s:=0.2',
                            '-p', f'topics:=["{kind.replace("_", "/") if kind == "supply_flow" else kind}"]'],
                           env=env, stdout=rlog, stderr=subprocess.STDOUT, start_new_session=True)
    time.sleep(1.0)
    report = Path(tmp) / f'{kind}_{rate}.json'
    t0 = time.monotonic()
    pub = subprocess.run([sys.executable, str(PUB), '--kinds', kind, '--rate', str(rate),
                          '--count', str(int(rate * seconds)), '--wait-subs', '--linger', '2.0',
                          '--report', str(report)], env=env, capture_output=True, text=True, timeout=600)
    wall = time.monotonic() - t0
    time.sleep(0.5)
    os.killpg(rec.pid, signal.SIGINT)
    rec.wait(60)
    published = sum(json.loads(report.read_text()).values())
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    received = sum(json.loads(meta['custom_data']['soft_quad.recorder.received']).values())
    written = sum(json.loads(meta['custom_data']['soft_quad.recorder.written']).values())
    dur = meta['duration']['nanoseconds'] * 1e-9
    size = sum(f.stat().st_size for f in bag.iterdir())
    return dict(kind=kind, nominal_hz=rate, published=published, received=received, written=written,
                lost=published - written, pub_rate_hz=published / dur if dur else 0.0,
                recorded_rate_hz=written / dur if dur else 0.0, bag_mib=size / 2**20, wall_s=wall,
                pub_rc=pub.returncode)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--seconds', type=float, default=5.0)
    ap.add_argument('--domain', type=int, default=88)
    ap.add_argument('--steps', default='supply_flow:1000,supply_flow:2000,supply_flow:5000,'
                                       'supply_flow:10000,limb_curves:1000,limb_curves:2000')
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        print(f'{"kind":12s} {"nominal":>8s} {"published":>9s} {"written":>8s} {"lost":>5s} '
              f'{"pub rate":>9s} {"rec rate":>9s} {"MiB":>6s}')
        for s in a.steps.split(','):
            kind, rate = s.split(':')
            r = step(kind, float(rate), a.seconds, a.domain, tmp)
            print(f'{r["kind"]:12s} {r["nominal_hz"]:8.0f} {r["published"]:9d} {r["written"]:8d} '
                  f'{r["lost"]:5d} {r["pub_rate_hz"]:9.0f} {r["recorded_rate_hz"]:9.0f} {r["bag_mib"]:6.2f}',
                  flush=True)


if __name__ == '__main__':
    main()
