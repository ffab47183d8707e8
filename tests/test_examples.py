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
        # the ratio is chaotic in round-off (docs/validation.md, "Classroom worksheet"): over the
        # twins of list order, CPU and compilation (fast_math on and off) it spans 0.958 to 1.290
        # (the narrowest pipe, four particles across, slowed by its walls); one pipe's twins
        # alone spread by up to 0.16 (10 mm: 0.960-1.115), so the band is that range widened by
        # 0.16 below and 0.11 above (a rigid-column estimate, not a fit)
        assert 0.8 < ratio < 1.4, (width, ratio)
    assert (tmp_path / "column_lengths.png").stat().st_size > 10_000
    # a second worksheet into the same folder keeps the first one's runs unless --force
    again = subprocess.run([sys.executable, str(ROOT / "examples" / "pipe_width_worksheet.py"), "--t-end", "0.7",
                            "--out", str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert again.returncode == 2 and "already holds results" in again.stderr, again.stderr[-2000:]
    assert "Traceback" not in again.stderr
