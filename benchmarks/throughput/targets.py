"""The issues' targets and the measured grids of ``swarm-ta bench`` (same unit as each rate)."""

from __future__ import annotations

PATHS = ("engine", "fused")
GRID_B = (1, 64, 1024)
GRID_N = (20, 200, 2000)
QUICK_GRID_B = (1, 64)
QUICK_GRID_N = (20, 200)

# Targets from the issues (same unit as the measurement's rate).
TARGET_STATIC_N20_B1024 = 2e7  # robot-ticks/s, trivial policy, N = 20, B = 1024, both cores
TARGET_EE_N20_B1024 = 1.5e7  # robot-ticks/s, bi-objective EE, N = 20, B = 1024
TARGET_PETTINGZOO = 2e5  # agent-steps/s, one env of 20 robots
TARGET_COST_RATIO_MAX = 3.0  # cost per robot-tick at N = 2000 over N = 20
TARGET_REPRODUCTION_S_MAX = 300.0  # whole paper reproduction, wall seconds
TARGET_HELP_S_MAX = 0.4  # `swarm-ta --help`, wall seconds in a fresh process
TARGET_RUN_ONE_SEED_S_MAX = 1.0  # `swarm-ta run` of one seed x 0.1 s, wall seconds, fresh process
