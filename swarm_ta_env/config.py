"""Validated, frozen configuration of the simulated world (SPEC sections 1-2).

Units are in the field names: metres (``_m``), seconds (``_s``), radians per second
(``_rad_s``), degrees (``_deg``). Every value the paper does not state is a field here,
with the SPEC's choice as its default.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass, replace
from typing import Any, NamedTuple

import numpy as np

CONTROL_MODES = ("async", "sync")


class MessageModel(NamedTuple):
    """A message model: ``code``, the integer the kernels dispatch on (the Params field
    ``message_model``), and a one-line ``description``."""

    code: int
    description: str


# THE table of the message models (WorldConfig.message_model takes a key). Each one's compiled
# delivery is one function in swarm_ta_env.sim.comms, listed by name in comms.MODEL_FUNCTIONS;
# a new model is that function, its MODEL_FUNCTIONS entry and an entry here.
MESSAGE_MODELS: dict[str, MessageModel] = {
    "inbox": MessageModel(0, "latest message of each sender since the reader's last loop, "
                             "delivered at each broadcast"),
    "snapshot": MessageModel(1, "latest broadcast of every robot now in range, filled after all "
                                "broadcasts of the tick"),
}


def check_range(name: str, value: Any, lo: float | None = None, hi: float | None = None, *,
                lo_open: bool = False, hi_open: bool = False, integer: bool = False) -> None:
    """Raise ``ValueError`` naming ``name``, ``value`` and the allowed range unless the value
    is a finite number (an integer when ``integer``) inside [lo, hi] (open ends as asked)."""
    lo_s = "-inf" if lo is None else f"{lo:g}"
    hi_s = "inf" if hi is None else f"{hi:g}"
    allowed = f"{'(' if lo_open or lo is None else '['}{lo_s}, {hi_s}{')' if hi_open or hi is None else ']'}"
    kind = "an integer" if integer else "a number"
    ok = isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))
    if ok and integer:
        ok = float(value).is_integer()
    if ok:
        v = float(value)
        ok = math.isfinite(v)
        if ok and lo is not None:
            ok = v > lo if lo_open else v >= lo
        if ok and hi is not None:
            ok = v < hi if hi_open else v <= hi
    if not ok:
        raise ValueError(f"{name} must be {kind} in {allowed}, got {value!r}")


def check_choice(name: str, value: Any, choices: tuple[str, ...]) -> None:
    """Raise ``ValueError`` unless ``value`` is one of ``choices`` (listed in the message)."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}")


@dataclass(frozen=True)
class WorldConfig:
    """Arena, robots, motion, sensing, control loops and messages.

    Attributes:
        n_robots: robots per environment (>= 1).
        arena_side_m: side of the square arena [0, side]^2.
        robot_radius_m: body radius (drawing only: bodies may overlap, no collisions).
        speed_m_s: forward speed.
        turn_rate_rad_s: in-place turning rate (left or right with p = 1/2).
        sense_range_m: obstacle sensing distance (robot centres, and the probe point ahead).
        sense_half_angle_deg: another robot is an obstacle within +- this angle of the heading.
        forward_mean_s: mean of the Exp-distributed FORWARD timer.
        turn_max_s: TURN timers are U(0, turn_max_s).
        comm_range_m: communication range, centre to centre (inclusive).
        dt_s: physics tick.
        duration_s: episode length (the episode has round(duration_s / dt_s) ticks).
        control: ``"async"`` (Exp(loop_mean_s) loop lengths, remainder-carrying clocks) or
            ``"sync"`` (every robot fires every ``control_period_s``, starting at the first tick).
        loop_mean_s: mean control-loop length in async mode.
        control_period_s: loop period in sync mode (a whole number of ticks).
        message_model: a key of :data:`MESSAGE_MODELS`: ``"inbox"`` (latest message of each
            sender since the reader's last loop) or ``"snapshot"`` (latest broadcast of every
            robot currently in range).
        inbox_capacity: inbox slots per robot; ``None`` picks min(n_robots - 1, 3 * expected
            robots in range + 16). Messages beyond it are dropped and counted.
        init_genome_low, init_genome_high: initial genomes are U(low, high) (SPEC: U(0, 1);
            other ranges only for ablations of the initial distribution).
    """

    n_robots: int = 20
    arena_side_m: float = 2.0
    robot_radius_m: float = 0.037
    speed_m_s: float = 0.129
    turn_rate_rad_s: float = 4.87
    sense_range_m: float = 0.10
    sense_half_angle_deg: float = 45.0
    forward_mean_s: float = 40.0
    turn_max_s: float = 4.5
    comm_range_m: float = 0.5
    dt_s: float = 0.01
    duration_s: float = 60.0
    control: str = "async"
    loop_mean_s: float = 0.1
    control_period_s: float = 0.1
    message_model: str = "inbox"
    inbox_capacity: int | None = None
    init_genome_low: float = 0.0
    init_genome_high: float = 1.0

    def __post_init__(self) -> None:
        check_range("n_robots", self.n_robots, 1, integer=True)
        check_range("arena_side_m", self.arena_side_m, 0, lo_open=True)
        check_range("robot_radius_m", self.robot_radius_m, 0)
        check_range("speed_m_s", self.speed_m_s, 0)
        check_range("turn_rate_rad_s", self.turn_rate_rad_s, 0, lo_open=True)
        check_range("sense_range_m", self.sense_range_m, 0)
        check_range("sense_half_angle_deg", self.sense_half_angle_deg, 0, 180)
        check_range("forward_mean_s", self.forward_mean_s, 0, lo_open=True)
        check_range("turn_max_s", self.turn_max_s, 0)
        check_range("comm_range_m", self.comm_range_m, 0)
        check_range("dt_s", self.dt_s, 0, 1.0, lo_open=True)
        check_range("duration_s", self.duration_s, self.dt_s)
        check_choice("control", self.control, CONTROL_MODES)
        check_range("loop_mean_s", self.loop_mean_s, 0, lo_open=True)
        check_range("control_period_s", self.control_period_s, self.dt_s)
        ratio = self.control_period_s / self.dt_s
        if abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(
                f"control_period_s must be a whole number of ticks (dt_s = {self.dt_s:g}), "
                f"got {self.control_period_s!r}")
        check_choice("message_model", self.message_model, tuple(MESSAGE_MODELS))
        if self.inbox_capacity is not None:
            check_range("inbox_capacity", self.inbox_capacity, 1, integer=True)
        check_range("init_genome_low", self.init_genome_low, 0.0, 1.0, hi_open=True)
        check_range("init_genome_high", self.init_genome_high, self.init_genome_low, 1.0, lo_open=True)
        object.__setattr__(self, "n_robots", int(self.n_robots))

    @property
    def n_ticks(self) -> int:
        """Ticks per episode."""
        return max(1, round(self.duration_s / self.dt_s))

    @property
    def control_period_ticks(self) -> int:
        """Ticks per loop in sync mode."""
        return round(self.control_period_s / self.dt_s)

    @property
    def resolved_inbox_capacity(self) -> int:
        """Inbox slots per robot actually allocated (at least 1)."""
        if self.inbox_capacity is not None:
            return int(self.inbox_capacity)
        area_frac = min(1.0, math.pi * self.comm_range_m**2 / self.arena_side_m**2)
        expected = (self.n_robots - 1) * area_frac
        return max(1, min(self.n_robots - 1, math.ceil(3 * expected + 16)))

    def replace(self, **changes: Any) -> WorldConfig:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict of the fields."""
        return asdict(self)

    @classmethod
    def at_density(cls, n_robots: int, reference_n: int = 20, reference_side_m: float = 2.0,
                   **kwargs: Any) -> WorldConfig:
        """A world whose arena side is scaled so the robot density equals that of
        ``reference_n`` robots in a ``reference_side_m`` square."""
        side = reference_side_m * math.sqrt(n_robots / reference_n)
        return cls(n_robots=n_robots, arena_side_m=side, **kwargs)


AUTO_ARENA = "auto"  # arena side that keeps the paper's density (SPEC section 9)
PAPER_N_ROBOTS = 20
PAPER_ARENA_SIDE_M = 2.0


def density_side_m(n_robots: int) -> float:
    """Arena side (m) that keeps the paper's density, 20 robots in 2 m x 2 m (5 robots per
    m^2): 2 sqrt(N / 20) m (SPEC section 9)."""
    check_range("n_robots", n_robots, 1, integer=True)
    return PAPER_ARENA_SIDE_M * math.sqrt(n_robots / PAPER_N_ROBOTS)


def resolve_arena_side(value: Any, n_robots: int, name: str = "arena_side_m") -> float:
    """An arena side in m from a number (> 0) or ``"auto"`` (:func:`density_side_m` of
    ``n_robots``); anything else raises ValueError naming ``name``, the value and the range."""
    side = value
    if isinstance(value, str):
        if value.strip().lower() == AUTO_ARENA:
            return density_side_m(n_robots)
        try:
            side = float(value)
        except ValueError:
            side = None
    if not (isinstance(side, numbers.Real) and not isinstance(side, bool)
            and math.isfinite(float(side)) and float(side) > 0):
        raise ValueError(f"{name} must be a number in (0, inf) or {AUTO_ARENA!r}, got {value!r}")
    return float(side)
