"""The multi-agent RL rows of ``swarm-ta bench``: the native TorchRL env (and the cost of its
guard on non-finite actions, as a share of a step), the PettingZoo env and TorchRL's
PettingZooWrapper (:mod:`benchmarks.throughput.envs`), and MAPPO training throughput
(:mod:`benchmarks.throughput.training`), as rows of :func:`benchmarks.throughput.harness.result_row`'s
shape. Skipped, with a row that says why, when the ``marl`` extra (torch, torchrl) is missing.
"""

from __future__ import annotations

import math
from typing import Any

from benchmarks.throughput.harness import result_row

TARGET_MAPPO_TRANSITIONS = 5e4  # robot transitions/s while training MAPPO on 2 cores (issue 11)


def _as_row(r: dict[str, Any], path: str) -> dict[str, Any]:
    """A :mod:`benchmarks.throughput.envs` dict completed with the keys every bench row has."""
    row = {"path": path, "B": r.get("B"), "N": r.get("N"), "cpu_s": math.nan,
           "target_kind": "min", **r}
    return row


def measure_marl(*, quick: bool = False, seconds: float = 1.5) -> list[dict[str, Any]]:
    """Rows of robot-steps/s (envs) and robot transitions/s (MAPPO training, full only)."""
    try:
        from benchmarks.throughput import envs as bench_marl
        from benchmarks.throughput import training as bench_train
    except ImportError as exc:  # the marl extra is not installed
        return [result_row("marl/unavailable", "native TorchRL env and MAPPO", path="torchrl",
                           B=None, N=None, rate=0.0, unit="robot-steps/s", wall_s=0.0, cpu_s=0.0,
                           available=False, reason=f"{type(exc).__name__}: {exc}")]
    secs = max(seconds, 0.3)
    rows = [_as_row(bench_marl.measure_native(loop="step", seconds=secs, numba_threads=1,
                                              torch_threads=1), "torchrl"),
            _as_row(bench_marl.measure_action_guard(seconds=secs, numba_threads=1,
                                                    torch_threads=1), "torchrl")]
    if quick:
        return rows
    rows.append(_as_row(bench_marl.measure_native(loop="rollout", seconds=secs, numba_threads=1,
                                                  torch_threads=1), "torchrl"))
    rows += [_as_row(r, "torchrl") for r in bench_marl.measure_sync_decisions(
        seconds=secs, numba_threads=1, torch_threads=1)]
    rows.append(_as_row(bench_marl.measure_pettingzoo_wrapper(seconds=secs, numba_threads=1,
                                                              torch_threads=1), "torchrl"))
    t = bench_train.measure_mappo_throughput()
    rows.append(result_row(
        "mappo/train", "MAPPO training (collection + PPO updates), sync loops", path="torchrl",
        B=t["n_envs"], N=t["n_robots"], rate=t["train_transitions_per_s"],
        unit="robot transitions/s", wall_s=math.nan, cpu_s=math.nan,
        target=TARGET_MAPPO_TRANSITIONS, rollout_transitions_per_s=t["rollout_transitions_per_s"]))
    return rows
