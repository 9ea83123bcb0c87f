"""scripts/reproduce.sh --quick runs the paper's experiments through the real
trial API and supply model and writes the comparison report."""
import hashlib
import os
import re
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_reproduce_quick(tmp_path):
    committed = REPO / "REPRODUCTION.md"
    before = hashlib.sha256(committed.read_bytes()).hexdigest()
    # quick mode's default output is runs/reproduce-quick.md, never the committed report
    from soft_quad_bringup.reproduce import default_output
    assert default_output(REPO, quick=True) == REPO / "runs" / "reproduce-quick.md"
    assert default_output(REPO, quick=False) == committed
    out = tmp_path / "runs" / "reproduce-quick.md"
    p = subprocess.run(["bash", str(REPO / "scripts" / "reproduce.sh"), "--quick", "--out", str(out)],
                       capture_output=True, text=True, timeout=600, env=dict(os.environ))
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    assert f"wrote {out}" in p.stdout
    assert hashlib.sha256(committed.read_bytes()).hexdigest() == before
    text = out.read_text()
    for heading in ("Table VI", "Table VII", "Tables VIII-IX", "Table X", "Where and why we differ"):
        assert heading in text, heading
    assert "Quick mode" in text
    # our Table VI peak speed carries a real number, beside the paper's; the net speed has its own row
    row = next(line for line in text.splitlines() if line.startswith("| peak speed, 1/30 s window |"))
    assert re.search(r"\| \d+\.\d \|", row) and "44.4" in row and "39.8" in row, row
    net = next(line for line in text.splitlines() if line.startswith("| net speed, along the initial heading |"))
    assert "44.4" not in net and "not in the paper" in net, net
    # Table VII: the peak angular speed per turn radius beside the paper's
    row = next(line for line in text.splitlines() if line.startswith("| right | 40 |"))
    assert re.search(r"\| right \| 40 \| \d+\.\d\d \| 2.36 \| 1.99 \|", row), row
    assert "3.46" in text
    # the figures are kept, and the report can be written from them again
    rows = out.with_suffix(".rows.json")
    again = tmp_path / "again.md"
    p2 = subprocess.run(["bash", str(REPO / "scripts" / "reproduce.sh"), "--quick", "--from-rows", str(rows),
                         "--out", str(again)], capture_output=True, text=True, timeout=120, env=dict(os.environ))
    assert p2.returncode == 0, p2.stdout[-3000:] + p2.stderr[-3000:]
    assert again.read_text().split("\n", 3)[3] == text.split("\n", 3)[3]
    # the progress lines name every run
    assert p.stdout.count("[reproduce] ") >= 7


def test_reproduce_rejects_bad_options(tmp_path):
    p = subprocess.run(["bash", str(REPO / "scripts" / "reproduce.sh"), "--duration-s", "-3"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "duration" in p.stderr


def test_crawl_veer_note():
    """The report says why a crawl between omega_d = 0 and pi did not cover the fixed distance, and only then."""
    import math

    from soft_quad_bringup.reproduce import crawl_veer_note
    assert crawl_veer_note([]) == []
    assert crawl_veer_note([0.0, math.pi]) == []
    text = " ".join(crawl_veer_note([math.pi / 2]))
    assert "mirror image" in text and "3 pi/2" in text and "MuJoCo" in text
    assert "benchmarks/crawl_yaw.py" in text and (REPO / "benchmarks" / "crawl_yaw.py").is_file()
