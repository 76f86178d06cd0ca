"""Phase by phase: where one robot-tick's time goes (issue 24, the in-cache floor).

The fused kernels run a tick as one compiled call, so a wall clock sees only the whole tick.
Here the same tick runs with the CPU's cycle counter read between its phases (LLVM's
``readcyclecounter``, converted to ns against ``time.perf_counter``), in the order the engine
runs them, on the same state: the run ends in the engine's own final state, bit for bit
(:func:`phase_rows` checks it against :meth:`SwarmEngine.run`). Two forms:

- ``serial``: :func:`swarm_ta_env.sim.ticks.run_ticks`'s sequence (motion, grid, clocks,
  measurement and messages, policy, apply, record) for every environment of a batch on ONE
  thread (the fused path of a batch, or the in-cache reference of a small swarm);
- ``threaded``: :func:`swarm_ta_env.sim.threaded.pipeline.run_ticks_par`'s steps for one large
  swarm on every numba thread, but one after the other (the pipeline overlaps the policy with
  the next motion steps, and apply + record with the motion draws and the grid update; the
  sum of the phases is therefore more than the pipelined tick, and ``overlap_ns`` says by how
  much).

Rows (``floor/{form}/{algorithm}/B{B}/N{N}/{phase}``) carry ``ns_per_robot_tick`` (wall time of
the phase over B N ticks) and ``share`` (of the phases' sum); the row ``.../total`` carries the
phases' sum and the plain fused run's cost (``fused_ns_per_robot_tick``, the engine's own
run of the same ticks, timed around :meth:`SwarmEngine.run`)::

    python -m benchmarks.throughput.floor --n-robots 100000 --ticks 100
    python -m benchmarks.throughput.floor --n-robots 20 --n-envs 1024 --ticks 100
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numba
import numpy as np
from llvmlite import ir
from numba import njit, prange, types
from numba.core import cgutils
from numba.extending import intrinsic

from agents.registry import make_policy
from benchmarks.throughput.harness import result_row
from swarm_ta_env.config import WorldConfig, check_range
from swarm_ta_env.sim import layout as L
from swarm_ta_env.sim.comms import measure_broadcast_inlined
from swarm_ta_env.sim.engine import SwarmEngine
from swarm_ta_env.sim.grid import build_grid, copy_positions, refresh_grid, update_grid
from swarm_ta_env.sim.kernels import apply_env, clocks_env, motion_env, record_env
from swarm_ta_env.sim.state import (
    SCRATCH_FIELDS,
    BatchArrays,
    Grid,
    env_of,
    landscape_of,
    params_of,
)
from swarm_ta_env.sim.threaded.parallel import (
    clock_draws,
    countdown_range,
    make_scratch,
    measure_broadcast_par,
    motion_draws_all,
    motion_steps_range,
)
from swarm_ta_env.sim.threaded.space_order import (
    copy_positions_slots,
    enter_space_order,
    leave_space_order,
    mark_draws,
    motion_draws_slots,
    rebuild_grid_slots,
    resort,
    update_grid_slots,
)
from swarm_ta_env.sim.ticks import policy_act, policy_env

SERIAL_PHASES = ("motion", "grid", "clocks", "measure+messages", "policy", "apply", "record")
THREADED_PHASES = ("motion steps", "motion draws", "grid update", "positions+countdown",
                   "re-sort", "clock draws", "measure+messages", "policy", "apply", "record",
                   "enter+leave")
"""The threaded form's phases; the last, the space order's permutations on entering and
leaving a run, is per call, not per tick (0 in index order)."""


@intrinsic
def cycles(typingctx: Any) -> Any:
    """The CPU's cycle counter (``llvm.readcyclecounter``: RDTSC on x86, a constant rate),
    int64, compiled only."""
    sig = types.int64()

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        fnty = ir.FunctionType(ir.IntType(64), [])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.readcyclecounter")
        return builder.call(fn, [])

    return sig, codegen


@njit(cache=True)
def _cycles_now() -> int:
    return cycles()


def cycles_per_ns(seconds: float = 0.05) -> float:
    """Cycle-counter ticks per ns, against ``time.perf_counter`` over ``seconds``."""
    _cycles_now()
    c0, t0 = _cycles_now(), time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        pass
    c1, t1 = _cycles_now(), time.perf_counter()
    return (c1 - c0) / ((t1 - t0) * 1e9)


def _accumulator(n_phases: int) -> np.ndarray:
    """int64[2 n_phases + 2]: cycles per phase, then the n_phases + 1 stamps of one tick."""
    return np.zeros(2 * n_phases + 2, dtype=np.int64)


@njit(cache=True, inline="always", _nrt=False)
def _add_laps(acc):
    """acc[q] += stamps[q + 1] - stamps[q] (the stamps: acc's second half)."""
    half = acc.shape[0] // 2
    for q in range(half - 1):
        acc[q] += acc[half + q + 1] - acc[half + q]


@njit(cache=True, inline="always", _nrt=False)
def _decide_apply_record(pol, s, p, land, k, out, acc, q):
    """The tick's last three phases (policy, apply, record; stamps q + 1 .. q + 3), then the
    tick's laps into acc."""
    stamps = acc[acc.shape[0] // 2:]
    policy_act(pol, s, k, out)
    stamps[q + 1] = cycles()
    apply_env(s, land, out[0], out[1], out[2])
    stamps[q + 2] = cycles()
    record_env(s, p, land, 0.0, k + 1)
    stamps[q + 3] = cycles()
    _add_laps(acc)


@njit(cache=True, _nrt=False)
def _serial_env(arrays, b, pol, t0, t1, out, acc):
    """Ticks t0 .. t1 - 1 of environment b (run_ticks' sequence), cycles of phase q into acc[q]
    (:func:`_accumulator`)."""
    st = BatchArrays(*arrays)
    s = env_of(st, b)
    p = params_of(st.params[b])
    land = landscape_of(st, b, True)
    polb = policy_env(pol, b)
    ob = out[b]
    r = s.robots
    stamps = acc[acc.shape[0] // 2:]  # the second half: this tick's cycle stamps
    for k in range(t0, t1):
        stamps[0] = cycles()
        motion_env(r, p, s.grid, s.rng, k)
        stamps[1] = cycles()
        refresh_grid(r, p, s.grid)
        stamps[2] = cycles()
        s.metrics[L.MT_LOOPS] += clocks_env(r, p, k, s.fires, s.rng)
        stamps[3] = cycles()
        s.metrics[L.MT_OVERFLOW] += measure_broadcast_inlined(s, p, land)
        stamps[4] = cycles()
        _decide_apply_record(polb, s, p, land, k, ob, acc, 4)
    st.ticks[b] = t1


@njit(cache=True)
def run_serial_phased(pol, t0, t1, out, acc, *arrays):
    """Every environment of the batch, one after the other on this thread (acc: an
    :func:`_accumulator` of 7 phases)."""
    n = arrays[0].shape[0]
    for b in range(n):
        _serial_env(arrays, b, pol, t0, t1, out, acc)


@njit(cache=True, parallel=True)
def _steps_par(r, p, g, tick, w, n_chunks, ordered):
    n = w.need.shape[0]
    for t in prange(n_chunks):
        lo = (t * n) // n_chunks
        hi = ((t + 1) * n) // n_chunks
        motion_steps_range(r, p, g, tick, w.need, w.rest, lo, hi)
        if ordered:
            mark_draws(w.need, w.robot_of, w.need_robot, lo, hi)


@njit(cache=True, parallel=True)
def _positions_countdown_par(r, g, p, tick, fires, n_chunks, w, ordered):
    n = fires.shape[0]
    for t in prange(n_chunks):
        lo = (t * n) // n_chunks
        hi = ((t + 1) * n) // n_chunks
        if ordered:
            copy_positions_slots(r, g, w.slot_items, lo, hi)
        else:
            copy_positions(r, g, lo, hi)
        countdown_range(r, p, tick, fires, lo, hi)


@njit(cache=True)
def _threaded(s, p, land, t0, t1, pol, out, n_threads, acc, sort_every):
    """run_ticks_par's steps, in sequence, cycles per phase into acc[q] (THREADED_PHASES);
    ``sort_every`` > 0: the motion fields in space order, as run_ticks_par keeps them."""
    n = s.fires.shape[0]
    ordered = sort_every > 0
    w = make_scratch(n, n_threads, ordered)
    nc = w.bufs.shape[0]
    r, g = s.robots, s.grid
    stamps = acc[acc.shape[0] // 2:]
    n_ph = acc.shape[0] // 2 - 1
    mg = Grid(g.start, w.slot_items, g.cell_of, g.buf, g.x, g.y) if ordered else g
    c0 = cycles()
    if ordered:
        enter_space_order(r, g, w.slot_of, w.robot_of, w.slot_items, w.slot_cell, w.tmp, nc, w.stay)
    acc[n_ph - 1] += cycles() - c0
    since = 0
    for k in range(t0, t1):
        stamps[0] = cycles()
        _steps_par(r, p, mg, k, w, nc, ordered)
        stamps[1] = cycles()
        if ordered:
            motion_draws_slots(r, p, mg, s.rng, w.need_robot, w.slot_of)
        else:
            motion_draws_all(r, p, g, s.rng, w.need)
        stamps[2] = cycles()
        if k == t0 and ordered:
            rebuild_grid_slots(r, p, g, w.slot_of, w.robot_of, w.slot_items, w.slot_cell)
        elif k == t0:
            build_grid(r, p, g)
        elif ordered:
            update_grid_slots(r, p, g, w.slot_of, w.robot_of, w.slot_items, w.slot_cell,
                              w.movers, w.old_cells, w.cells, w.items2, w.slots2, w.stay, k)
        else:
            update_grid(r, p, g, w.movers, w.old_cells, w.cells, w.items2, w.stay, k)
        stamps[3] = cycles()
        _positions_countdown_par(r, g, p, k, s.fires, nc, w, ordered)
        stamps[4] = cycles()
        since += 1
        if ordered and since >= sort_every:
            resort(r, g, w.slot_of, w.robot_of, w.slot_items, w.slot_cell, w.tmp, nc, w.stay)
            since = 0
        stamps[5] = cycles()
        nf = clock_draws(p, s.fires, s.rng, w.fire_idx, w.words)
        s.metrics[L.MT_LOOPS] += nf
        stamps[6] = cycles()
        s.metrics[L.MT_OVERFLOW] += measure_broadcast_par(s, p, land, w.fire_idx, nf, w.bufs,
                                                          w.words, w.slot_of)
        stamps[7] = cycles()
        _decide_apply_record(pol, s, p, land, k, out, acc, 7)
        acc[n_ph - 1] -= stamps[n_ph] - stamps[n_ph - 1]  # no lap for the per-call phase
    c0 = cycles()
    if ordered:
        leave_space_order(r, w.slot_of, w.tmp, nc)
    acc[n_ph - 1] += cycles() - c0


@njit(cache=True, _nrt=False)
def _threaded_env(arrays, pol, t0, t1, out, n_threads, acc, sort_every):
    st = BatchArrays(*arrays)
    _threaded(env_of(st, 0), params_of(st.params[0]), landscape_of(st, 0, True), t0, t1,
              policy_env(pol, 0), out[0], n_threads, acc, sort_every)
    st.ticks[0] = t1


@njit(cache=True)
def run_threaded_phased(pol, t0, t1, out, n_threads, acc, sort_every, *arrays):
    """One swarm (B = 1) on ``n_threads`` threads, phase by phase (acc: an
    :func:`_accumulator` of len(THREADED_PHASES) phases), the motion fields in space order
    re-sorted every ``sort_every`` ticks (0: index order)."""
    _threaded_env(arrays, pol, t0, t1, out, n_threads, acc, sort_every)


def _engine(n_robots: int, n_envs: int, algorithm: str, seed: int) -> tuple[SwarmEngine, Any]:
    world = WorldConfig.at_density(n_robots, duration_s=60.0)
    engine = SwarmEngine(world, "scenario1", 0.5, n_envs)
    policy = make_policy(algorithm)
    seeds = list(range(seed, seed + n_envs))
    engine.reset(seeds)
    policy.reset(n_envs, n_robots, seeds)
    return engine, policy


def _state(engine: SwarmEngine) -> dict[str, np.ndarray]:
    return {k: np.array(v, copy=True) for k, v in engine.state._asdict().items()
            if k not in SCRATCH_FIELDS}


def phase_rows(n_robots: int = 100_000, n_envs: int = 1, algorithm: str = "biobjective_ee", *,
               ticks: int = 100, warm_ticks: int = 20, threads: int | None = None,
               seed: int = 0) -> list[dict[str, Any]]:
    """Per-phase cost of ``ticks`` ticks after ``warm_ticks`` (paper density, scenario1,
    w = 0.5). One swarm of at least the engine's ``intra_env_min_robots`` on more than one
    thread is timed in the ``threaded`` form, anything else in the ``serial`` form on one
    thread. Raises if the phased run does not end in the plain run's state."""
    check_range("ticks", ticks, 1, integer=True)
    check_range("warm_ticks", warm_ticks, 1, integer=True)
    old_threads = numba.get_num_threads()
    numba.set_num_threads(old_threads if threads is None else int(threads))
    try:
        plain, pol_a = _engine(n_robots, n_envs, algorithm, seed)
        phased, pol_b = _engine(n_robots, n_envs, algorithm, seed)
        threaded = phased.intra_env
        plain.run(pol_a.compiled(), warm_ticks)
        t0 = time.perf_counter()
        plain.run(pol_a.compiled(), warm_ticks + ticks)
        fused_s = time.perf_counter() - t0
        phases = THREADED_PHASES if threaded else SERIAL_PHASES
        acc = _accumulator(len(phases))
        out = np.zeros((n_envs, 3, n_robots))
        pb = pol_b.compiled()
        args = phased.state.arrays()
        used = numba.get_num_threads()
        if threaded:
            phased.run(pb, warm_ticks)
            run_threaded_phased(pb, warm_ticks, warm_ticks + ticks, out, used, acc,
                                phased.sort_every_ticks, *args)
        else:
            if used > 1 and n_envs > 1:  # the serial form runs on one thread: time the plain
                numba.set_num_threads(1)  # run on one as well
                ref, pol_c = _engine(n_robots, n_envs, algorithm, seed)
                ref.run(pol_c.compiled(), warm_ticks)
                t0 = time.perf_counter()
                ref.run(pol_c.compiled(), warm_ticks + ticks)
                fused_s = time.perf_counter() - t0
            phased.run(pb, warm_ticks)
            run_serial_phased(pb, warm_ticks, warm_ticks + ticks, out, acc, *args)
            used = 1
        phased._tick = warm_ticks + ticks
        a, b = _state(plain), _state(phased)
        differ = [k for k in a if not np.array_equal(a[k], b[k], equal_nan=True)]
        if differ:
            raise AssertionError(f"the phased run differs from the plain run in {differ}")
    finally:
        numba.set_num_threads(old_threads)
    per_ns = cycles_per_ns()
    robot_ticks = n_envs * n_robots * ticks
    ns = acc[:len(phases)] / per_ns / robot_ticks
    total = float(ns.sum())
    form = "threaded" if threaded else "serial"
    base = f"floor/{form}/{algorithm}/B{n_envs}/N{n_robots}"
    rows = []
    for name, v in zip(phases, ns, strict=True):
        rows.append(result_row(f"{base}/{name}", f"{form} tick, phase {name}", path="fused", B=n_envs,
                               N=n_robots, rate=1e9 / v if v > 0 else 0.0, unit="robot-ticks/s",
                               wall_s=float(v) * robot_ticks * 1e-9, cpu_s=0.0, threads=used,
                               phase=name, ns_per_robot_tick=float(v), share=float(v) / total))
    fused_ns = fused_s * 1e9 / robot_ticks
    rows.append(result_row(f"{base}/total", f"{form} tick, sum of the phases", path="fused",
                           B=n_envs, N=n_robots, rate=1e9 / total, unit="robot-ticks/s",
                           wall_s=total * robot_ticks * 1e-9, cpu_s=0.0, threads=used, phase="total",
                           ns_per_robot_tick=total, share=1.0, fused_ns_per_robot_tick=fused_ns,
                           overlap_ns=total - fused_ns, ticks=ticks))
    return rows


def relabel_in_space_order(engine: SwarmEngine, policy_state: np.ndarray) -> np.ndarray:
    """Renumber the robots of environment 0 in the order of their grid cells (index order
    inside a cell), in place: every per-robot array of the engine's state and the policy's
    ``policy_state[0]`` (float64[fields, N]), and the senders held in the inboxes. The run goes
    on as another run of the same model (its draws fall to other robots), with index order =
    space order: the upper bound of what storing robots in space order could save, with
    today's kernels. Returns the permutation (new index -> old)."""
    s = engine.state
    perm = np.argsort(s.cell_of[0], kind="stable")
    inv = np.empty_like(perm)
    inv[perm] = np.arange(perm.size)
    s.robots[0] = s.robots[0][:, perm]
    for a in (s.fires, s.inbox_n, s.inbox_msg, s.last_bcast, s.has_bcast):
        a[0] = a[0][perm]
    s.inbox_src[0] = inv[s.inbox_src[0][perm]]
    policy_state[0] = policy_state[0][:, perm]
    return perm


def space_order_gain(n_robots: int = 100_000, algorithm: str = "biobjective_ee", *,
                     ticks: int = 50, rounds: int = 4, warm_ticks: int = 20,
                     stripes: int | None = None, seed: int = 0,
                     sort_every: int = 0) -> list[dict[str, Any]]:
    """Phase costs of one large swarm (threaded form) in index order and after
    :func:`relabel_in_space_order`, ``rounds`` x ``ticks`` ticks each, alternating (so the
    host's drift falls on both; ``stripes``: the parallel steps' chunks, default numba's
    thread count; 1 runs the threaded kernels on one thread, which keeps a busy host's
    scheduling out of the comparison): rows ``floor/space_order/{algorithm}/N{N}/{phase}`` with
    ``index_ns``, ``space_ns`` (per robot-tick) and ``ratio`` (space / index). The upper bound
    of what a stored order can give. ``sort_every`` > 0 times the stored order instead (the
    engine's own, :mod:`swarm_ta_env.sim.threaded.space_order`, re-sorted every ``sort_every``
    ticks, entered and left once per round): rows ``floor/stored_order/...``."""
    check_range("rounds", rounds, 1, integer=True)
    check_range("sort_every", sort_every, 0, integer=True)
    runs = []
    for relabel in (False, True):
        engine, policy = _engine(n_robots, 1, algorithm, seed)
        if not engine.intra_env:
            raise ValueError("space_order_gain needs the threaded path (N >= intra_env_min_robots, "
                             "more than one numba thread)")
        pol = policy.compiled()
        engine.run(pol, warm_ticks)
        if relabel and sort_every == 0:
            relabel_in_space_order(engine, pol.ps)
        runs.append((engine, pol, _accumulator(len(THREADED_PHASES))))
    out = np.zeros((1, 3, n_robots))
    used = numba.get_num_threads() if stripes is None else int(stripes)
    for q in range(rounds):
        for a, (engine, pol, acc) in (enumerate(runs) if q % 2 == 0 else list(enumerate(runs))[::-1]):
            t0 = warm_ticks + q * ticks
            run_threaded_phased(pol, t0, t0 + ticks, out, used, acc, sort_every if a else 0,
                                *engine.state.arrays())
    per_ns = cycles_per_ns()
    scale = 1.0 / (per_ns * n_robots * ticks * rounds)
    n_ph = len(THREADED_PHASES)
    idx_ns, sp_ns = runs[0][2][:n_ph] * scale, runs[1][2][:n_ph] * scale
    rows = []
    for name, a, b in [*zip(THREADED_PHASES, idx_ns, sp_ns, strict=True),
                       ("total", idx_ns.sum(), sp_ns.sum())]:
        kind = "stored_order" if sort_every else "space_order"
        how = f"stored in space order, re-sorted every {sort_every} ticks" if sort_every else \
            "renumbered in space order"
        rows.append(result_row(f"floor/{kind}/{algorithm}/N{n_robots}/{name}",
                               f"phase {name}, robots {how}", path="fused", B=1,
                               N=n_robots, rate=1e9 / b if b > 0 else 0.0, unit="robot-ticks/s",
                               wall_s=float(b) * n_robots * ticks * rounds * 1e-9, cpu_s=0.0,
                               threads=used, phase=name, index_ns=float(a), space_ns=float(b),
                               ratio=float(b / a) if a > 0 else 1.0))
    return rows


def main(argv: list[str] | None = None) -> int:
    """Command line: print :func:`phase_rows` as a table."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n-robots", type=int, default=100_000)
    ap.add_argument("--n-envs", type=int, default=1)
    ap.add_argument("--algorithm", default="biobjective_ee")
    ap.add_argument("--ticks", type=int, default=100)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--stripes", type=int, default=None,
                    help="--space-order: chunks of the parallel steps (1: one thread)")
    ap.add_argument("--space-order", action="store_true",
                    help="phase costs in index order against robots renumbered in space order")
    ap.add_argument("--sort-every", type=int, default=0,
                    help="--space-order: time the stored space order, re-sorted every K ticks")
    a = ap.parse_args(argv)
    if a.space_order:
        for r in space_order_gain(a.n_robots, a.algorithm, ticks=a.ticks, stripes=a.stripes,
                                  sort_every=a.sort_every):
            print(f"{r['name']:<64} index {r['index_ns']:8.2f}  space {r['space_ns']:8.2f} "
                  f"ns/robot-tick  ratio {r['ratio']:.3f}")
        return 0
    rows = phase_rows(a.n_robots, a.n_envs, a.algorithm, ticks=a.ticks, threads=a.threads)
    for r in rows:
        extra = (f"   (plain fused run {r['fused_ns_per_robot_tick']:.1f})" if r["phase"] == "total"
                 else f"   {100 * r['share']:5.1f} %")
        print(f"{r['name']:<64} {r['ns_per_robot_tick']:8.2f} ns/robot-tick{extra}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
