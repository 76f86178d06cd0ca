"""A plug-in policy with a compiled form reaches the fused path (agents/base.py ``Policy.compiled``,
agents/loop.py): a toy compiled policy ("every firing robot sets its genome to c"), in a module
on a temporary sys.path named as ``module:factory``, runs through ``run_episodes`` on the fused
path, bit for bit like the tick-by-tick engine path, and leaves no trace in the kernels' disk
cache (swarm_ta_env/sim/ticks.py ``check_policy``): a later process that cannot import the
plug-in still loads the fused kernel.

The runs happen in subprocesses on a copy of this process's numba cache, so that nothing they
compile reaches the cache that other tests and runs share.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from swarm_ta_env import kernel_cache

pytestmark = pytest.mark.slow  # the fused kernel compiles for the plug-in's type (~30 s)

REPO = Path(__file__).resolve().parents[2]
C = 0.3125  # the toy policy's genome
PLUGIN = f'''
"""A user's compiled policy: every firing robot sets its genome to c, keeps its message."""
from typing import NamedTuple

import numpy as np
from numba import njit

from agents.base import Policy
from swarm_ta_env.sim.ticks import register_policy


class ConstantRecord(NamedTuple):
    c: np.ndarray  # float64[B]: the genome of environment b's firing robots ([1] per environment)


@njit(cache=True, _nrt=False)
def _env(pol, b):
    return ConstantRecord(pol.c[b:b + 1])


@njit(cache=True, _nrt=False)
def _act(pol, s, tick, out):
    r = s.robots
    for i in range(out.shape[1]):
        out[0, i] = pol.c[0] if s.fires[i] else r.genome[i]
        out[1, i] = r.msg_y[i]
        out[2, i] = r.msg_rho[i]


register_policy(ConstantRecord, _env, _act)


class ConstantGenome(Policy):
    name = "constant_genome"

    def __init__(self, c):
        self.c = float(c)
        self._c = np.zeros(0)

    def reset(self, n_envs, n_robots, seeds):
        self._c = np.full(n_envs, self.c)

    def act(self, view):
        return np.where(view.fires, self.c, view.genomes), view.msg_y.copy(), view.msg_rho.copy()

    def compiled(self):
        return ConstantRecord(self._c)


def make():
    return ConstantGenome({C!r})
'''
RUN = """
import sys
import numpy as np
from agents.loop import run_episodes
from swarm_ta_env.config import WorldConfig

kw = dict(seeds=[3, 4], world=WorldConfig(n_robots=12, duration_s=2.0), optimality_gap=False,
          record_series=True, record_genomes=True)
out = {}
for path in ("auto", "engine"):
    res = run_episodes("toy_compiled_plugin:make", "scenario2", 0.5, path=path, **kw)
    out[path + "_path"] = np.array(res.path)
    out[path + "_series"], out[path + "_genomes"] = res.series, res.genomes
    out.update({f"{path}_metric_{k}": v for k, v in res.metrics.items()})
np.savez(sys.argv[1], **out)
"""
LATER = """
from agents.loop import run_episodes
from swarm_ta_env.config import WorldConfig
res = run_episodes("biobjective_ee", "scenario2", 0.5, seeds=2,
                   world=WorldConfig(n_robots=12, duration_s=1.0), optimality_gap=False)
assert res.path == "fused"
"""


def _python(code: str, *args: str, cache: Path, extra_path: Path | None = None) -> None:
    env = {k: v for k, v in os.environ.items() if k != kernel_cache.ROOT_VAR}
    paths = [str(REPO)] + ([str(extra_path)] if extra_path else [])
    env.update(PYTHONPATH=os.pathsep.join(paths), NUMBA_CACHE_DIR=str(cache), NUMBA_NUM_THREADS="1")
    subprocess.run([sys.executable, "-c", code, *args], env=env, cwd=REPO, check=True, timeout=900)


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, np.ndarray], Path]:
    """The plug-in's runs on the auto and engine paths, and the cache copy they ran on."""
    tmp = tmp_path_factory.mktemp("compiled_plugin")
    (tmp / "plugin").mkdir()
    (tmp / "plugin" / "toy_compiled_plugin.py").write_text(PLUGIN)
    cache = tmp / "numba"
    live = kernel_cache.configure()
    if live and Path(live).is_dir():
        shutil.copytree(live, cache)
    _python(RUN, str(tmp / "out.npz"), cache=cache, extra_path=tmp / "plugin")
    with np.load(tmp / "out.npz") as f:
        return dict(f), cache


def test_the_plugin_runs_on_the_fused_path_and_equals_the_engine_path(runs):
    out, _ = runs
    assert str(out["auto_path"]) == "fused" and str(out["engine_path"]) == "engine"
    keys = sorted(k[len("auto_"):] for k in out if k.startswith("auto_") and k != "auto_path")
    assert "metric_peak_total" in keys and "genomes" in keys
    for k in keys:
        assert np.array_equal(out["auto_" + k], out["engine_" + k]), k


def test_the_plugin_decides_what_it_says(runs):
    out, _ = runs
    g = out["auto_genomes"]  # [run, tick, robot]
    start = g[:, :1, :]
    assert not np.any(start == C)
    assert np.all((g == C) | (g == start))  # a robot's genome is its initial one until it fires, then c
    assert np.all(g[:, -1, :] == C)  # in 2 s every robot fired (loops of 0.1 s on average)


def test_the_plugin_leaves_the_kernels_cache_loadable_without_it(runs):
    _, cache = runs
    for index in cache.rglob("*.nbi"):  # the package kernels' indexes never name the plug-in
        if not index.name.startswith("toy_compiled_plugin"):
            assert b"toy_compiled_plugin" not in index.read_bytes(), index.name
    _python(LATER, cache=cache)  # the plug-in is not importable here
