"""A new message model is one compiled function plus its two table entries
(swarm_ta_env/config.py ``MESSAGE_MODELS``, swarm_ta_env/sim/comms.py ``MODEL_FUNCTIONS``).

numba bakes the models into the cached tick kernels, so a model cannot be added to a running
process: this test adds a toy model, "nearest_only" (each firing robot keeps the broadcast of
its nearest robot in range only), to a copy of the package, exactly where a contributor would,
and checks the engine's inboxes on a hand-built arrangement of robots, in a subprocess with its
own numba cache.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import swarm_ta_env
from swarm_ta_env import kernel_cache
from swarm_ta_env.config import WorldConfig

pytestmark = pytest.mark.slow  # the subprocess compiles the tick kernels (~30-60 s)

TOY_FUNCTION = '''
@njit(cache=True, _nrt=False)
def nearest_only_model(s: EnvState, p: Params, i: int, k: int) -> int:
    """"nearest_only", after all broadcasts: each firing robot's inbox holds the last broadcast
    of the nearest other robot in range only (the lowest index on ties), or nothing."""
    r, g, box = s.robots, s.grid, s.inbox
    px, py, buf = r.pos_x, r.pos_y, g.buf
    for n in range(s.fires.shape[0]):
        if not s.fires[n]:
            continue
        in_range = gather(px, py, g.x, g.y, p, g.start, g.items, n, p.comm_r, buf)
        best, best_d2 = -1, np.inf
        for a in range(in_range):  # in index order
            j = buf[a]
            d2 = (px[j] - px[n]) ** 2 + (py[j] - py[n]) ** 2
            if j != n and box.has_last[j] and d2 < best_d2:
                best, best_d2 = j, d2
        box.count[n] = 0 if best < 0 else 1
        if best >= 0:
            box.sender[n, 0] = best
            for f in range(box.msg.shape[2]):
                box.msg[n, 0, f] = box.last[best, f]
    return 0


'''
REGISTRY = "MODEL_FUNCTIONS: dict[str, tuple[str, Callable[..., int]]] = {\n"
TABLE = "MESSAGE_MODELS: dict[str, MessageModel] = {\n"

# robots at (x, 1.0), x in eighths of a metre (exact distances), comm range 0.5 m, and one far
# below the line; robot n's nearest robot in range, worked out by hand (robot 6 at 1.25 has
# robots 3 and 5 both 0.25 away: the lower index wins; robot 7 has nobody within 0.5 m)
XS = [0.25, 0.5, 0.625, 1.0, 1.875, 1.5, 1.25, 1.0]
YS = [1.0] * 7 + [0.25]
NEAREST = [1, 2, 1, 6, 5, 6, 3, None]

ROLLOUT = """
import json, sys
import numpy as np
from swarm_ta_env.config import WorldConfig
from swarm_ta_env.sim import layout as L
from swarm_ta_env.sim.engine import SwarmEngine

xs, ys = json.loads(sys.argv[1])
world = WorldConfig(n_robots=len(xs), control="sync", control_period_s=0.01, comm_range_m=0.5,
                    message_model="nearest_only", duration_s=1.0)
e = SwarmEngine(world, "scenario2", 0.5, 1)
e.reset([5])
R = e.state.robots[0]
R[L.POS_X], R[L.POS_Y] = xs, ys
R[L.MOTION], R[L.MOTION_TIMER] = L.TURN, 10.0  # turning on the spot: they stay where they are put
fires = e.begin_tick()  # sync: every robot fires at tick 0, broadcasts, and reads its inbox
print(json.dumps({"fires": fires[0].tolist(), "count": e.inbox_count[0].tolist(),
                  "sender": e.state.inbox_src[0, :, 0].tolist(), "first": e.inbox_messages[0, :, 0].tolist(),
                  "own": np.stack([e.genomes[0], e.pi[0], e.msg_y[0], e.msg_rho[0]], axis=1).tolist(),
                  "overflow": float(e.state.metrics[0, L.MT_OVERFLOW])}))
"""


def _add_toy_model(package: Path) -> None:
    """The contributor's edit: the function and its registry entry in comms.py, the name, code
    and description in config.py."""
    comms, config = package / "sim" / "comms.py", package / "config.py"
    src = comms.read_text()
    assert src.count(REGISTRY) == 1, "comms.MODEL_FUNCTIONS is no longer declared as this test expects"
    comms.write_text(src.replace(REGISTRY, TOY_FUNCTION + REGISTRY
                                 + '    "nearest_only": (AFTER_BROADCASTS, nearest_only_model),\n'))
    src = config.read_text()
    assert src.count(TABLE) == 1, "config.MESSAGE_MODELS is no longer declared as this test expects"
    config.write_text(src.replace(TABLE, TABLE + '    "nearest_only": MessageModel(2, "the nearest '
                                  'robot in range only"),\n'))


def test_a_toy_model_added_in_two_table_entries_and_one_function_delivers_as_defined(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="message_model"):  # the unchanged package does not know it
        WorldConfig(message_model="nearest_only")
    src = tmp_path / "src"
    shutil.copytree(Path(swarm_ta_env.__file__).parent, src / "swarm_ta_env",
                    ignore=shutil.ignore_patterns("__pycache__"))
    _add_toy_model(src / "swarm_ta_env")
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", kernel_cache.ROOT_VAR)}
    env.update(PYTHONPATH=str(src), SWARM_TA_NUMBA_CACHE=str(tmp_path / "cache"), NUMBA_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", ROLLOUT, json.dumps([XS, YS])], env=env, cwd=src,
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    got = json.loads(out.stdout)

    assert all(got["fires"]) and got["overflow"] == 0.0
    assert got["count"] == [0 if j is None else 1 for j in NEAREST]
    for n, j in enumerate(NEAREST):
        if j is not None:
            assert got["sender"][n] == j, n
            assert got["first"][n] == got["own"][j], n  # the sender's broadcast (x, Pi, y, rho)
