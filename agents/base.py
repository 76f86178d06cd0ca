"""The one interface every controller implements (rule-based now, learned later).

A policy is reset with the batch shape and one seed per environment, then called once per
tick with a :class:`LoopView` of the robots whose control loop fires. It returns the new
genome x (in [0, 1]), message sign y (+1 / -1) and rho of every robot as float64[B, N]
arrays; the engine reads only the firing entries. Per-robot internal state (x', Pi', ...)
lives in the policy's own [B, N] arrays.

A policy whose decisions are compiled code can also run inside the fused kernel (the whole
episode in one compiled call, :func:`agents.loop.run_episodes`): it says so by returning its
compiled record from :meth:`Policy.compiled` (the default, None, keeps it on the tick-by-tick
path).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypeAlias

import numpy as np

CompiledPolicy: TypeAlias = tuple
"""A compiled policy record: an instance of a NamedTuple class registered with
:func:`swarm_ta_env.sim.ticks.register_policy` (batch form, leading axis B), what
:meth:`swarm_ta_env.SwarmEngine.run` takes."""


@dataclass(frozen=True)
class LoopView:
    """What the robots see at a tick (arrays over [B, N] unless noted).

    fires: bool, whose loop fires now; genomes: own x_n; pi: own Pi_n just measured;
    msg_y / msg_rho: own current message fields; inbox_count: M (int32);
    inbox_messages: float64[B, N, C, 4], slot s < M holds (x_m, Pi_m, y_m, rho_m) of a
    distinct sender, in order of first arrival.
    """

    fires: np.ndarray
    genomes: np.ndarray
    pi: np.ndarray
    msg_y: np.ndarray
    msg_rho: np.ndarray
    inbox_count: np.ndarray
    inbox_messages: np.ndarray

    @classmethod
    def from_engine(cls, engine) -> LoopView:
        """Zero-copy view of a :class:`swarm_ta_env.SwarmEngine` after ``begin_tick``."""
        return cls(engine.state.fires, engine.genomes, engine.pi, engine.msg_y, engine.msg_rho,
                   engine.inbox_count, engine.inbox_messages)


class Policy(ABC):
    """Base class of every controller. Subclasses set ``name`` and implement :meth:`reset` and
    :meth:`act`; one whose decisions are compiled also implements :meth:`compiled`."""

    name: str = "policy"

    @abstractmethod
    def reset(self, n_envs: int, n_robots: int, seeds: Sequence[int]) -> None:
        """Start new episodes for a batch of ``n_envs`` x ``n_robots``; one seed per env."""

    @abstractmethod
    def act(self, view: LoopView) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """New (x, y, rho), float64[B, N] each, for the firing robots of ``view``."""

    def compiled(self) -> CompiledPolicy | None:
        """This policy as a compiled policy record (:data:`CompiledPolicy`) for the batch of its
        last :meth:`reset`, holding views of its arrays (running it advances this policy's
        state), or None (the default): the policy has no compiled form and runs by :meth:`act`.
        With a record and a compiled landscape, :func:`agents.loop.run_episodes` runs the whole
        episode in the fused kernel; its results must equal :meth:`act`'s tick by tick. Called
        once before the first reset (to choose the path) and after every reset."""
        return None
