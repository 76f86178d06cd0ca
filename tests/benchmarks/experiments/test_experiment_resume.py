"""Kill a real ``swarm-ta experiment`` process with SIGKILL mid-grid, restart it, and compare
the final table with an uninterrupted run."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from benchmarks.experiments.definitions import load_definition
from benchmarks.experiments.runner import run_in_memory
from benchmarks.experiments.store import canonical, read_results

# 44 cells of 2 seeds x 20 s: long enough (a few seconds) to be killed after a few parts
RESUME = """
id = "resume"
seeds = 2
duration_s = 20.0

[grid]
scenario = ["scenario1"]
algorithm = ["individual_random_walk", "baseline_ee", "affinity_ee", "biobjective_ee"]
w = { start = 0.0, stop = 1.0, step = 0.1 }
message_model = ["inbox"]
comm_range_m = [0.5]
noise_std = [0.0]
sigma_exp = ["table2"]
"""


def _command(definition, out):
    return [sys.executable, "-m", "swarm_ta_cli", "experiment", str(definition), "--out", str(out),
            "--workers", "1", "--cells-per-task", "1", "--no-progress"]


@pytest.mark.slow
def test_sigkill_and_restart_finish_the_grid_exactly_once(write_definition, tmp_path):
    """~12 s: two subprocess starts plus the grid once in-process."""
    path = write_definition(RESUME)
    d = load_definition(path)
    n_cells = len(d.cells())
    out = tmp_path / "out"
    proc = subprocess.Popen(_command(path, out), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    deadline = time.monotonic() + 120
    parts_dir = out / "parts"
    while time.monotonic() < deadline:
        if parts_dir.exists() and len(list(parts_dir.glob("part-*.parquet"))) >= 3:
            break
        if proc.poll() is not None:
            pytest.fail(f"the run ended before it could be killed: {proc.stderr.read().decode()}")
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL
    stored = len(list(parts_dir.glob("part-*.parquet")))
    assert 3 <= stored < n_cells, "the kill should land mid-grid"
    assert not (out / "results.parquet").exists()

    done = subprocess.run(_command(path, out), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    m = re.search(r"ran (\d+) cells .*; (\d+) cells were already stored", done.stderr)
    assert m, done.stderr
    ran, skipped = int(m.group(1)), int(m.group(2))
    assert skipped == stored and ran + skipped == n_cells  # no finished cell repeated

    _, table = read_results(out)
    assert not table.duplicated(["cell_index", "seed"]).any()
    pd.testing.assert_frame_equal(canonical(table), run_in_memory(d))
