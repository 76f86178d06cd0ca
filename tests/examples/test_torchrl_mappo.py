"""examples/torchrl_mappo.py: TorchRL's multi-agent PPO tutorial loop on the native env."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest

pytest.importorskip("torchrl")

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "torchrl_mappo.py"
ARGS = ["--iterations", "2", "--frames-per-batch", "240", "--max-steps", "20", "--epochs", "2",
        "--minibatch-size", "60", "--n-robots", "5", "--seed", "3"]


def load():
    spec = importlib.util.spec_from_file_location("torchrl_mappo_example", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.usefixtures("one_numba_thread")
@pytest.mark.parametrize("extra", [[], ["--ippo"]])
def test_tutorial_loop_trains_and_is_reproducible(extra):
    mod = load()
    first = mod.main(ARGS + extra)
    assert len(first) == 2
    # scenario1 at w = 0.5 without noise: Pi in [0, 1], so an episode of 20 loops sums to [0, 20]
    # per robot; each 240-frame batch holds 12 envs x 20 steps, so every iteration ends episodes
    assert all(math.isfinite(v) and 0.0 < v <= 20.0 for v in first)
    assert mod.main(ARGS + extra) == first  # seeded: env streams, torch init and sampling
