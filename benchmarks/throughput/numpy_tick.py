"""A plain numpy implementation of the simulator's tick: the speed reference of the fused path.

:class:`NumpySwarm` is what one would write without a compiler: every step vectorised over the
robots of one swarm with numpy (no Python loop over robots), the neighbour grid a sort by cell.
It is a speed reference, not a second simulator: its results follow the same rules but are not
bit-identical to the engine's (other random streams, other summation order).

What a tick does (the order of :mod:`swarm_ta_env.sim.kernels`):

1. motion: the random walk (FORWARD at ``speed_m_s`` with an Exp(``forward_mean_s``) timer,
   TURN in place at ``turn_rate_rad_s`` for U(0, ``turn_max_s``)); obstacles are the arena walls
   (the point ``sense_range_m`` ahead outside it) and other robots within ``sense_range_m`` and
   the sensing half-angle, seen at the start-of-tick positions, along the post-rotation heading
   for a turn that ends; positions are clamped into the arena;
2. the neighbour grid (cells at least as wide as the communication range) from the new positions;
3. async control loops: clocks lose ``dt_s``, a robot whose clock is <= 0 fires and adds an
   Exp(``loop_mean_s``) draw;
4. each firing robot measures its local mean genome over the robots within ``comm_range_m``
   (itself included) and Pi = (1 - w)(f(x) + noise) + w(g(local mean) + noise), and records its
   broadcast (x, Pi, y, rho);
5. a static genome policy: firing robots keep their genome and message fields;
6. apply and record: f(x) of the firing robots is refreshed, and L = sum f(x), G = N g(mean
   genome), F = (1 - w) L + w G.

What it does not do: deliver messages into inboxes (only each robot's last broadcast is kept),
sync control loops, the ``safe_until`` skip of obstacle scans, batches of several swarms, landscapes
that are not Gaussian mixtures, series, trajectories or episode metrics beyond the last L, G, F.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from benchmarks.throughput.harness import rate_of, ratio_row, result_row
from benchmarks.throughput.paths import measure_engine
from benchmarks.throughput.targets import NUMPY_REFERENCE_N
from swarm_ta_env.config import WorldConfig, check_range
from swarm_ta_env.scenarios import GaussianMixture, make_scenario

OFFSETS = tuple((dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1))  # the 3 x 3 cell block


def mixture(table: np.ndarray, x: np.ndarray) -> np.ndarray:
    """A Gaussian mixture (float64[K, 3] of centre, width, weight) at every point of ``x``."""
    c, s, wt = table[:, 0], table[:, 1], table[:, 2]
    return (wt * np.exp(-(((x[:, None] - c) / s) ** 2))).sum(axis=1)


class Grid:
    """Robots sorted by cell (cells of ``cell_w`` m, ``ncx`` per side): ``order`` (robot
    indices in cell order) and ``start`` (cell c's robots are ``order[start[c]:start[c + 1]]``)."""

    def __init__(self, x: np.ndarray, y: np.ndarray, cell_w: float, ncx: int) -> None:
        self.cell_w, self.ncx = cell_w, ncx
        self.cx = np.minimum((x / cell_w).astype(np.int64), ncx - 1)
        self.cy = np.minimum((y / cell_w).astype(np.int64), ncx - 1)
        cell = self.cx * ncx + self.cy
        self.order = np.argsort(cell, kind="stable")
        self.start = np.zeros(ncx * ncx + 1, np.int64)
        np.cumsum(np.bincount(cell, minlength=ncx * ncx), out=self.start[1:])

    def candidates(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every (query position, robot) pair of the queried robots ``q`` and the robots of the
        3 x 3 cells around each (the query itself included): two int arrays of equal length,
        the first indexing ``q``."""
        if q.size == 0:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        qcx, qcy, ncx = self.cx[q], self.cy[q], self.ncx
        lo, cnt = [], []
        for dx, dy in OFFSETS:
            gx, gy = qcx + dx, qcy + dy
            ok = (gx >= 0) & (gx < ncx) & (gy >= 0) & (gy < ncx)
            c = np.where(ok, gx * ncx + gy, 0)
            lo.append(self.start[c])
            cnt.append(np.where(ok, self.start[c + 1] - self.start[c], 0))
        lo_a, cnt_a = np.concatenate(lo), np.concatenate(cnt)
        total = int(cnt_a.sum())
        seg = np.repeat(np.arange(lo_a.size) % q.size, cnt_a)  # the query of each pair
        first = np.cumsum(cnt_a) - cnt_a
        pos = np.arange(total) - np.repeat(first - lo_a, cnt_a)
        return seg, self.order[pos]


class NumpySwarm:
    """One swarm of ``world.n_robots`` robots stepped by :meth:`tick` (see the module
    docstring for what a tick does and does not do); ``scenario``'s f and g must be Gaussian
    mixtures (every built-in scenario's are)."""

    def __init__(self, world: WorldConfig, scenario: str = "scenario1", w: float = 0.5,
                 seed: int = 0) -> None:
        scen = make_scenario(scenario)
        if not (isinstance(scen.f, GaussianMixture) and isinstance(scen.g, GaussianMixture)):
            raise ValueError("NumpySwarm needs a scenario whose f and g are Gaussian mixtures")
        self.world, self.w, self.noise = world, float(w), float(scen.noise_std)
        self.ftab, self.gtab = scen.f.table, scen.g.table
        self.rng = np.random.default_rng(seed)
        n, side, rng = world.n_robots, world.arena_side_m, self.rng
        reach = max(world.comm_range_m, world.sense_range_m, 1e-9)
        self.ncx = max(1, int(side / reach))
        self.cell_w = side / self.ncx
        self.x, self.y = side * rng.random(n), side * rng.random(n)
        self.heading = 2.0 * math.pi * rng.random(n)
        self.hc, self.hs = np.cos(self.heading), np.sin(self.heading)
        self.genome = world.init_genome_low + (world.init_genome_high - world.init_genome_low) * rng.random(n)
        self.msg_y = np.where(rng.random(n) < 0.5, -1.0, 1.0)
        self.msg_rho = np.zeros(n)
        self.turning = np.zeros(n, bool)
        self.turn_dir = np.ones(n)
        self.timer = rng.exponential(world.forward_mean_s, n)
        self.clock = rng.exponential(world.loop_mean_s, n)
        self.pi = np.zeros(n)
        self.last = np.zeros((n, 4))  # last broadcast (x, Pi, y, rho)
        self.f_cache = mixture(self.ftab, self.genome)
        self.grid = Grid(self.x, self.y, self.cell_w, self.ncx)
        self.gx, self.gy = self.x.copy(), self.y.copy()  # the positions the grid holds
        self.fires = np.zeros(n, bool)
        self.ticks = 0
        self.L = self.G = self.F = 0.0

    def obstacle(self, q: np.ndarray, hx: np.ndarray, hy: np.ndarray) -> np.ndarray:
        """Whether each robot of ``q`` (unit look direction (hx, hy)) sees a wall or another
        robot ahead, from the positions the grid holds."""
        wd = self.world
        rs = wd.sense_range_m
        px, py = self.x[q] + rs * hx, self.y[q] + rs * hy
        wall = (px < 0.0) | (px > wd.arena_side_m) | (py < 0.0) | (py > wd.arena_side_m)
        seg, j = self.grid.candidates(q)
        dx, dy = self.gx[j] - self.gx[q][seg], self.gy[j] - self.gy[q][seg]
        d2 = dx * dx + dy * dy
        cosa = math.cos(math.radians(wd.sense_half_angle_deg))
        seen = (d2 > 0.0) & (d2 <= rs * rs) & (dx * hx[seg] + dy * hy[seg] >= cosa * np.sqrt(d2))
        return wall | (np.bincount(seg[seen], minlength=q.size) > 0)

    def local_mean(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mean genome of the robots within communication range of each robot of ``q`` (itself
        included), and how many they are."""
        seg, j = self.grid.candidates(q)
        dx, dy = self.x[j] - self.x[q][seg], self.y[j] - self.y[q][seg]
        near = dx * dx + dy * dy <= self.world.comm_range_m ** 2
        k = np.bincount(seg[near], minlength=q.size)
        return np.bincount(seg[near], weights=self.genome[j[near]], minlength=q.size) / k, k

    def tick(self) -> None:
        """Advance the swarm by one tick of ``world.dt_s`` (steps 1-6 of the module docstring)."""
        wd, rng = self.world, self.rng
        dt, dturn = wd.dt_s, wd.turn_rate_rad_s * wd.dt_s
        self.gx, self.gy = self.x.copy(), self.y.copy()  # start-of-tick positions
        # 1. motion
        ends = self.turning & (self.timer - dt <= 0.0)
        look = np.flatnonzero(~self.turning | ends)
        h = self.heading[look] + np.where(ends[look], self.turn_dir[look] * dturn, 0.0)
        hit = np.zeros(self.x.size, bool)
        hit[look] = self.obstacle(look, np.where(ends[look], np.cos(h), self.hc[look]),
                                  np.where(ends[look], np.sin(h), self.hs[look]))
        fwd = ~self.turning
        start = fwd & (hit | (self.timer <= 0.0))
        move = np.flatnonzero(fwd & ~start)
        step, side = wd.speed_m_s * dt, wd.arena_side_m
        self.x[move] = np.clip(self.x[move] + step * self.hc[move], 0.0, side)
        self.y[move] = np.clip(self.y[move] + step * self.hs[move], 0.0, side)
        self.timer[move] -= dt
        turn = np.flatnonzero(self.turning)
        self.heading[turn] += self.turn_dir[turn] * dturn
        self.timer[turn] -= dt
        over = turn[self.timer[turn] <= 0.0]
        again, back = over[hit[over]], over[~hit[over]]
        self.timer[again] = wd.turn_max_s * rng.random(again.size)
        self.turning[back] = False
        self.timer[back] = rng.exponential(wd.forward_mean_s, back.size)
        self.hc[back], self.hs[back] = np.cos(self.heading[back]), np.sin(self.heading[back])
        new = np.flatnonzero(start)
        self.turning[new] = True
        self.turn_dir[new] = np.where(rng.random(new.size) < 0.5, 1.0, -1.0)
        self.timer[new] = wd.turn_max_s * rng.random(new.size)
        # 2. grid, 3. clocks
        self.grid = Grid(self.x, self.y, self.cell_w, self.ncx)
        self.clock -= dt
        self.fires = self.clock <= 0.0
        fire = np.flatnonzero(self.fires)
        self.clock[fire] += rng.exponential(wd.loop_mean_s, fire.size)
        # 4. measure and broadcast
        xbar, _ = self.local_mean(fire)
        nf = rng.normal(0.0, self.noise, fire.size) if self.noise > 0 else 0.0
        ng = rng.normal(0.0, self.noise, fire.size) if self.noise > 0 else 0.0
        x = self.genome[fire]
        w = self.w
        self.pi[fire] = (1.0 - w) * (mixture(self.ftab, x) + nf) + w * (mixture(self.gtab, xbar) + ng)
        self.last[fire] = np.column_stack((x, self.pi[fire], self.msg_y[fire], self.msg_rho[fire]))
        # 5. the static policy keeps every genome; 6. apply and record
        self.genome[fire] = x
        self.f_cache[fire] = mixture(self.ftab, x)
        n = self.genome.size
        self.L = float(self.f_cache.sum())
        self.G = n * float(mixture(self.gtab, np.array([self.genome.mean()]))[0])
        self.F = (1.0 - self.w) * self.L + self.w * self.G
        self.ticks += 1


def measure_numpy_tick(n_robots: int, *, seconds: float = 1.5, min_ticks: int = 3,
                       scenario: str = "scenario1", w: float = 0.5) -> dict[str, Any]:
    """Robot-ticks per wall second of :class:`NumpySwarm` (one swarm of ``n_robots`` robots at
    the paper's density, :meth:`WorldConfig.at_density`), after one untimed tick, for at least
    ``min_ticks`` ticks and ``seconds`` wall seconds (numpy's element-wise work runs on one
    thread)."""
    check_range("n_robots", n_robots, 1, integer=True)
    check_range("min_ticks", min_ticks, 1, integer=True)
    check_range("seconds", seconds, 0)
    swarm = NumpySwarm(WorldConfig.at_density(int(n_robots)), scenario, w)
    swarm.tick()
    ticks = 0
    cpu0, t0 = time.process_time(), time.perf_counter()
    while ticks < min_ticks or time.perf_counter() - t0 < seconds:
        swarm.tick()
        ticks += 1
    wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    rate = n_robots * ticks / wall
    return result_row(f"numpy_tick/static/N{n_robots}", "plain numpy tick, static genomes",
                      path="numpy", B=1, N=n_robots, rate=rate, unit="robot-ticks/s", wall_s=wall,
                      cpu_s=cpu, ticks=ticks, robot_ticks=n_robots * ticks,
                      ns_per_robot_tick=1e9 / rate if rate > 0 else 0.0)


def fused_over_numpy_row(fused: dict[str, Any], numpy_row: dict[str, Any]) -> dict[str, Any]:
    """The fused path's robot-ticks/s over the plain numpy tick's (unit ``ratio``), two rows of
    the same swarm size measured in the same run."""
    n = numpy_row["N"]
    return ratio_row(
        f"fused_over_numpy/static/N{n}",
        f"fused path / plain numpy tick, one swarm of {n:,} robots, static genomes",
        rate_of(f"fused path, {fused['threads']} thread(s)", fused["rate"], "robot-ticks/s"),
        rate_of("plain numpy tick (NumpySwarm), 1 thread", numpy_row["rate"], "robot-ticks/s"),
        path="numpy", B=1, N=n, wall_s=fused["wall_s"] + numpy_row["wall_s"],
        cpu_s=fused["cpu_s"] + numpy_row["cpu_s"], threads=fused["threads"])


def measure_fused_over_numpy(n_robots: int = NUMPY_REFERENCE_N, *,
                             seconds: float = 1.5) -> list[dict[str, Any]]:
    """One swarm of ``n_robots`` robots with static genomes on the fused path (every numba
    thread) and as :class:`NumpySwarm`, one after the other: both rows and
    :func:`fused_over_numpy_row`."""
    fused = measure_engine(1, n_robots, path="fused", algorithm="static", seconds=seconds)
    reference = measure_numpy_tick(n_robots, seconds=seconds)
    return [fused, reference, fused_over_numpy_row(fused, reference)]
