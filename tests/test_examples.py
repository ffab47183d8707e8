"""The classroom worksheet in examples/ runs, at a shorter end time, and reads its answers."""

import pytest
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_pipe_width_worksheet_prints_periods_near_the_rigid_column_estimate(tmp_path):
    r = subprocess.run([sys.executable, str(ROOT / "examples" / "pipe_width_worksheet.py"), "--t-end", "0.7",
                        "--out", str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    rows = re.findall(r"^\s*([\d.]+) mm\s+([\d.]+) mm\s+([\d.]+) mm\s+([\d.]+) s\s+([\d.]+) s\s+([\d.]+)$",
                      r.stdout, flags=re.M)
    assert len(rows) == 3, r.stdout
    for width, peak, rest, period, rigid, ratio in (tuple(map(float, row)) for row in rows):
        assert peak > 1.3 * rest  # the column overshoots its rest length (measured 1.46 to 1.58 times)
        # measured 0.958 to 1.20 at l0 = 2 mm (the narrowest pipe, four particles across, is
        # slowed by its walls), 0.96 to 1.29 over four round-off twins of each run
        # (benchmarks/list_order_twins.py); the estimate is a rigid-column model, so a wide band
        assert 0.8 < ratio < 1.4, (width, ratio)
    assert (tmp_path / "column_lengths.png").stat().st_size > 10_000
    # a second worksheet into the same folder keeps the first one's runs unless --force
    again = subprocess.run([sys.executable, str(ROOT / "examples" / "pipe_width_worksheet.py"), "--t-end", "0.7",
                            "--out", str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert again.returncode == 2 and "already holds results" in again.stderr, again.stderr[-2000:]
    assert "Traceback" not in again.stderr
