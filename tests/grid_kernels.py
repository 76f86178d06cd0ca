"""Compiled adapters that the grid tests share: one environment's grid built from its
positions (:func:`swarm_ta_env.sim.grid.build_grid`) as the reference the grid shortcuts must
equal, and the names of the engine's grid arrays they compare."""

from __future__ import annotations

from numba import njit

from swarm_ta_env.sim.grid import build_grid
from swarm_ta_env.sim.state import BatchArrays, env_of, params_of

GRID = ("cell_start", "cell_items", "cell_of", "cell_x", "cell_y")  # EngineState's grid arrays


@njit(_nrt=False)
def build_env0(arrays):
    """Rebuild environment 0's grid from its positions (``arrays``: ``EngineState.arrays()``)."""
    st = BatchArrays(*arrays)
    s = env_of(st, 0)
    build_grid(s.robots, params_of(st.params[0]), s.grid)
