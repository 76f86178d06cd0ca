"""A slow, obviously-correct reference simulator of SPEC sections 1-2 and 5 (for tests only).

:class:`ReferenceSwarm` simulates ONE environment robot by robot with plain Python floats and
lists: every neighbour question is answered by a brute-force loop over all robots (no grid),
each robot's inbox is a ``dict`` ``{sender: (x, Pi, y, rho)}`` (insertion order = order of first
arrival; a newer message from the same sender replaces the value in place). It is written from
the SPEC, not from the compiled kernels, and exists so that the fast batched engine
(:class:`swarm_ta_env.sim.engine.SwarmEngine`) can be checked against it bit for bit.

To make bit-for-bit agreement possible it follows the tick order and the order of random draws
fixed in the :mod:`swarm_ta_env.sim.kernels` docstring, draws from the same per-environment engine
stream (:func:`swarm_ta_env.sim.rng.seed_states`, xoshiro256**) with the same draw functions, and
adds floats in robot-index order. Units: metres, seconds, radians.

Usage mirrors the engine, for one environment::

    ref = ReferenceSwarm(world, "scenario1", w=0.5)
    ref.reset(seed)
    while not ref.done:
        fires = ref.begin_tick()                   # list[bool], one per robot
        ...                                        # read ref.robots[i], ref.robots[i].inbox
        ref.end_tick(new_x, new_y, new_rho)        # sequences of N floats
    ref.episode_metrics()                          # dict of floats
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from swarm_ta_env.config import WorldConfig
from swarm_ta_env.scenarios import GaussianMixture, Landscape, Scenario, make_scenario, mixture_value
from swarm_ta_env.sim.metrics import CONVERGENCE_FRACTION
from swarm_ta_env.sim.rng import exponential, normal, seed_states, uniform_open

Message = tuple[float, float, float, float]  # (x, Pi, y, rho)


def sum_in_order(values: Sequence[float]) -> float:
    """Left-to-right float sum (``sum`` itself is compensated from Python 3.12 on)."""
    total = 0.0
    for v in values:
        total += v
    return total


@dataclass
class RefRobot:
    """State of one robot (positions in m, heading in rad, timers and clock in s)."""

    x: float
    y: float
    heading: float
    genome: float
    msg_y: float
    msg_rho: float = 0.0
    forward: bool = True  # motion state: FORWARD (True) or TURN (False)
    timer: float = 0.0  # s left in the current motion state
    turn_dir: float = 1.0  # +1 counter-clockwise, -1 clockwise
    clock: float = 0.0  # s until the next control loop (async mode)
    pi: float = 0.0  # Pi measured at the last loop
    xbar_local: float = 0.0  # local mean genome at the last loop
    n_in_range: int = 0  # robots in range at the last loop, itself included
    noise_f: float = 0.0
    noise_g: float = 0.0
    f_value: float = 0.0  # noise-free f(genome)
    ahead: bool = False  # obstacle flag of the current tick
    inbox: dict[int, Message] = field(default_factory=dict)
    last_broadcast: Message | None = None


class ReferenceSwarm:
    """One environment of SPEC sections 1-2, simulated robot by robot.

    Args:
        world: the world (arena, motion, loops, messages).
        scenario: a built-in scenario name or a :class:`Scenario`.
        w: weight of the global objective, Pi = (1 - w) f + w g.
    """

    def __init__(self, world: WorldConfig, scenario: str | Scenario, w: float) -> None:
        self.world = world
        self.scenario = make_scenario(scenario)
        self.w = float(w)
        self.n = world.n_robots
        self.capacity = world.resolved_inbox_capacity
        self.half_angle = math.radians(world.sense_half_angle_deg)
        self.robots: list[RefRobot] = []
        self.tick = 0

    # ------------------------------------------------------------ landscapes
    def f(self, x: float) -> float:
        """Noise-free local objective at one genome."""
        return self._evaluate(self.scenario.f, x)

    def g(self, xbar: float) -> float:
        """Noise-free global objective at one mean genome."""
        return self._evaluate(self.scenario.g, xbar)

    @staticmethod
    def _evaluate(fn: Landscape, x: float) -> float:
        if isinstance(fn, GaussianMixture):
            return float(mixture_value(fn.table, x))
        return float(np.asarray(fn(np.array([x], dtype=np.float64)), dtype=np.float64)[0])

    # ------------------------------------------------------------ geometry
    def distance(self, i: int, j: int) -> float:
        """Centre-to-centre distance of robots i and j (m)."""
        a, b = self.robots[i], self.robots[j]
        return math.hypot(b.x - a.x, b.y - a.y)

    def in_range(self, i: int) -> list[int]:
        """Robots within communication range of i (inclusive), i itself included, ascending."""
        return [j for j in range(self.n) if self.distance(i, j) <= self.world.comm_range_m]

    def obstacle_ahead(self, i: int, heading: float) -> bool:
        """SPEC section 1: the point sense_range ahead is outside the arena, or another robot's
        centre is within sense_range and within +- the half angle of ``heading``."""
        r = self.world.sense_range_m
        side = self.world.arena_side_m
        me = self.robots[i]
        px = me.x + r * math.cos(heading)
        py = me.y + r * math.sin(heading)
        if not (0.0 <= px <= side and 0.0 <= py <= side):
            return True
        for j in range(self.n):
            d = self.distance(i, j)
            if j == i or d == 0.0 or d > r:  # a coincident centre has no direction
                continue
            other = self.robots[j]
            cos_angle = ((other.x - me.x) * math.cos(heading) + (other.y - me.y) * math.sin(heading)) / d
            if math.acos(max(-1.0, min(1.0, cos_angle))) <= self.half_angle:
                return True
        return False

    # ------------------------------------------------------------ episode
    def reset(self, seed: int) -> None:
        """Initial state (SPEC section 1), drawing per robot: x, y, heading, genome, y sign,
        FORWARD timer and (async) clock."""
        wd = self.world
        self.rng = seed_states([seed])[0][0].copy()  # the environment's engine stream
        self.robots = []
        for _ in range(self.n):
            px = wd.arena_side_m * uniform_open(self.rng)
            py = wd.arena_side_m * uniform_open(self.rng)
            heading = 2.0 * math.pi * uniform_open(self.rng)
            genome = wd.init_genome_low + (wd.init_genome_high - wd.init_genome_low) * uniform_open(self.rng)
            sign = 1.0 if uniform_open(self.rng) < 0.5 else -1.0
            robot = RefRobot(x=px, y=py, heading=heading, genome=genome, msg_y=sign)
            robot.timer = exponential(self.rng, wd.forward_mean_s)
            if wd.control == "async":
                robot.clock = exponential(self.rng, wd.loop_mean_s)
            robot.f_value = self.f(genome)
            self.robots.append(robot)
        self.tick = 0
        self.fires = [False] * self.n
        self.loops = 0
        self.dropped = 0
        self.series_f: list[float] = []
        self.series_l: list[float] = []
        self.series_g: list[float] = []
        self.series_xbar: list[float] = []
        self._record()

    @property
    def done(self) -> bool:
        """True once all ticks of the episode have run."""
        return self.tick >= self.world.n_ticks

    def begin_tick(self) -> list[bool]:
        """Motion, clocks, measurement and messages of one tick; returns which loops fire."""
        self._move()
        self.fires = self._clocks()
        self.loops += sum(self.fires)
        firing = [i for i in range(self.n) if self.fires[i]]
        # all firing robots measure and broadcast before any reads its inbox (SPEC section 2)
        for i in firing:
            self._measure(i)
        for i in firing:
            self._broadcast(i)
        if self.world.message_model == "snapshot":
            for i in firing:
                self._fill_snapshot(i)
        return list(self.fires)

    def end_tick(self, new_x: Sequence[float], new_y: Sequence[float], new_rho: Sequence[float]) -> None:
        """Firing robots adopt genome ``new_x[i]``, message sign ``+1 if new_y[i] >= 0 else -1``
        and ``new_rho[i]``, then clear their inboxes; L, G, F are recorded."""
        for i in range(self.n):
            if self.fires[i]:
                robot = self.robots[i]
                robot.genome = float(new_x[i])
                robot.msg_y = 1.0 if new_y[i] >= 0.0 else -1.0
                robot.msg_rho = float(new_rho[i])
                robot.f_value = self.f(robot.genome)
                robot.inbox.clear()
        self.tick += 1
        self._record()

    # ------------------------------------------------------------ the steps of a tick
    def _move(self) -> None:
        wd = self.world
        dt = wd.dt_s
        turn_step = wd.turn_rate_rad_s * dt
        # obstacle flags first, all from the start-of-tick positions
        for i, robot in enumerate(self.robots):
            if robot.forward:
                robot.ahead = self.obstacle_ahead(i, robot.heading)
            elif robot.timer - dt <= 0.0:  # the turn ends this tick: look along the new heading
                robot.ahead = self.obstacle_ahead(i, robot.heading + robot.turn_dir * turn_step)
            else:
                robot.ahead = False
        for robot in self.robots:
            if robot.forward:
                if robot.ahead or robot.timer <= 0.0:
                    robot.forward = False
                    robot.turn_dir = 1.0 if uniform_open(self.rng) < 0.5 else -1.0
                    robot.timer = wd.turn_max_s * uniform_open(self.rng)
                else:
                    step = wd.speed_m_s * dt
                    robot.x = min(max(robot.x + step * math.cos(robot.heading), 0.0), wd.arena_side_m)
                    robot.y = min(max(robot.y + step * math.sin(robot.heading), 0.0), wd.arena_side_m)
                    robot.timer -= dt
            else:
                robot.heading += robot.turn_dir * turn_step
                robot.timer -= dt
                if robot.timer <= 0.0:
                    if not robot.ahead:
                        robot.forward = True
                        robot.timer = exponential(self.rng, wd.forward_mean_s)
                    else:  # keep turning the same way with a fresh timer
                        robot.timer = wd.turn_max_s * uniform_open(self.rng)

    def _clocks(self) -> list[bool]:
        wd = self.world
        if wd.control == "sync":
            return [self.tick % wd.control_period_ticks == 0] * self.n
        fires = []
        for robot in self.robots:
            robot.clock -= wd.dt_s
            fire = robot.clock <= 0.0
            if fire:
                robot.clock += exponential(self.rng, wd.loop_mean_s)
            fires.append(fire)
        return fires

    def _measure(self, i: int) -> None:
        robot = self.robots[i]
        near = self.in_range(i)
        robot.n_in_range = len(near)
        robot.xbar_local = sum_in_order([self.robots[j].genome for j in near]) / len(near)
        if self.scenario.noise_std > 0.0:
            robot.noise_f = normal(self.rng, 0.0, self.scenario.noise_std)
            robot.noise_g = normal(self.rng, 0.0, self.scenario.noise_std)
        f_measured = self.f(robot.genome) + robot.noise_f
        g_measured = self.g(robot.xbar_local) + robot.noise_g
        robot.pi = (1.0 - self.w) * f_measured + self.w * g_measured

    def _broadcast(self, i: int) -> None:
        robot = self.robots[i]
        robot.last_broadcast = (robot.genome, robot.pi, robot.msg_y, robot.msg_rho)
        if self.world.message_model != "inbox":
            return
        for j in self.in_range(i):
            if j != i:
                self._deliver(self.robots[j].inbox, i, robot.last_broadcast)

    def _fill_snapshot(self, i: int) -> None:
        inbox = self.robots[i].inbox
        inbox.clear()
        for j in self.in_range(i):
            message = self.robots[j].last_broadcast
            if j != i and message is not None:
                self._deliver(inbox, j, message)

    def _deliver(self, inbox: dict[int, Message], sender: int, message: Message) -> None:
        if sender in inbox or len(inbox) < self.capacity:
            inbox[sender] = message
        else:
            self.dropped += 1

    def _record(self) -> None:
        """Noise-free L, G, F of the true swarm (SPEC section 5)."""
        local = sum_in_order([r.f_value for r in self.robots])
        xbar = sum_in_order([r.genome for r in self.robots]) / self.n
        glob = self.n * self.g(xbar)
        self.series_l.append(local)
        self.series_g.append(glob)
        self.series_f.append((1.0 - self.w) * local + self.w * glob)
        self.series_xbar.append(xbar)

    # ------------------------------------------------------------ metrics
    def episode_metrics(self) -> dict[str, float]:
        """The metrics of :meth:`SwarmEngine.episode_metrics` for this environment."""
        dt = self.world.dt_s
        series = self.series_f
        peak = 0
        for k in range(1, len(series)):
            if series[k] > series[peak]:  # the first maximum
                peak = k
        threshold = series[0] + CONVERGENCE_FRACTION * (series[peak] - series[0])
        converged = next(k for k in range(len(series)) if series[k] >= threshold)
        ticks = max(self.tick, 1)
        genomes = np.array([r.genome for r in self.robots])
        return {
            "peak_local": self.series_l[peak],
            "peak_global": self.series_g[peak],
            "peak_total": series[peak],
            "peak_time_s": peak * dt,
            "mean_total": sum_in_order(series[1:]) / ticks,
            "convergence_time": converged * dt,
            "final_xbar": float(genomes.mean()),
            "final_genome_std": float(genomes.std()),
            "loop_rate_hz": self.loops / (self.n * ticks * dt),
            "messages_dropped": float(self.dropped),
        }
