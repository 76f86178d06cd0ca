"""The multi-agent RL rows of ``swarm-ta bench``: the native TorchRL env's guard on non-finite
actions (as a share of a step), one decision per sync loop, TorchRL's PettingZooWrapper
(:mod:`benchmarks.throughput.torchrl_env`), and MAPPO training throughput
(:mod:`benchmarks.throughput.training`). The native env's own rate is measured beside its
peer, VMAS (:mod:`benchmarks.throughput.peers`). Skipped, with a row that says why, when the
``marl`` extra (torch, torchrl) is missing.
"""

from __future__ import annotations

import math
from typing import Any

from benchmarks.throughput.harness import result_row, unavailable_row
from benchmarks.throughput.targets import TARGET_MAPPO_TRANSITIONS


def measure_marl(*, quick: bool = False, seconds: float = 1.5) -> list[dict[str, Any]]:
    """Rows of the action guard (both), sync decisions and the wrapper (robot-steps/s) and
    MAPPO training (robot transitions/s; full only), on one numba and one torch thread."""
    try:
        from benchmarks.throughput import torchrl_env as T
        from benchmarks.throughput import training
    except ImportError as exc:  # the marl extra is not installed
        return [unavailable_row("marl/unavailable", "native TorchRL env and MAPPO",
                                f"{type(exc).__name__}: {exc}", path="torchrl", unit="robot-steps/s")]
    secs = max(seconds, 0.3)
    rows = [T.measure_action_guard(seconds=secs, numba_threads=1, torch_threads=1)]
    if quick:
        return rows
    rows += T.measure_sync_decisions(seconds=secs, numba_threads=1, torch_threads=1)
    rows.append(T.measure_pettingzoo_wrapper(seconds=secs, numba_threads=1, torch_threads=1))
    t = training.measure_mappo_throughput()
    rows.append(result_row(
        "mappo/train", "MAPPO training (collection + PPO updates), sync loops", path="torchrl",
        B=t["n_envs"], N=t["n_robots"], rate=t["train_transitions_per_s"],
        unit="robot transitions/s", wall_s=math.nan, cpu_s=math.nan,
        target=TARGET_MAPPO_TRANSITIONS, rollout_transitions_per_s=t["rollout_transitions_per_s"]))
    return rows
