"""swarm_ta_env.kernel_cache: numba's cache follows every edit of the kernels' sources.

numba keys a cached kernel by its own file only; the engine's tick kernel (``sim/kernels.py``)
inlines the measurement of ``sim/comms.py``. Here a copy of the package runs a short rollout,
then ``comms.py`` is edited (the measured local fitness halved), then reverted: the rollout must
follow each edit, and the reverted source must find its first compile again.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import swarm_ta_env
from swarm_ta_env import kernel_cache

pytestmark = pytest.mark.slow  # three subprocesses, two of which compile the tick kernels (~25 s each)

ROLLOUT = """
import hashlib, numpy as np, os
from swarm_ta_env.sim.engine import SwarmEngine
from swarm_ta_env.config import WorldConfig
e = SwarmEngine(WorldConfig(n_robots=10), "scenario2", 0.5, n_envs=1)
e.reset([3])
x = np.full((1, 10), 0.3)
for _ in range(50):
    e.begin_tick(); e.end_tick(x, x, x)
print(hashlib.sha256(e.pi.tobytes()).hexdigest(), os.environ["NUMBA_CACHE_DIR"])
"""


def _rollout(src: Path, cache: Path) -> tuple[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", kernel_cache.ROOT_VAR)}
    env.update(PYTHONPATH=str(src), XDG_CACHE_HOME=str(cache))
    out = subprocess.run([sys.executable, "-c", ROLLOUT], env=env, cwd=src, capture_output=True,
                         text=True, check=True, timeout=600).stdout.split()
    return out[0], out[1]


def test_source_hash_follows_kernels_and_what_they_import_only(tmp_path: Path) -> None:
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from pkg.sub.b import B\n@njit\ndef k():\n    return B\n")
    (pkg / "sub" / "b.py").write_text("B = 2\n")
    (pkg / "cli.py").write_text("import pkg.a\n")  # imports a kernel module, is not imported by one
    first = kernel_cache.source_hash([pkg])
    assert sorted(kernel_cache.kernel_sources([pkg])) == ["pkg.a", "pkg.sub.b"]
    (pkg / "sub" / "b.py").write_text("B = 3\n")  # a constant the kernel reads
    assert kernel_cache.source_hash([pkg]) != first
    (pkg / "sub" / "b.py").write_text("B = 2\n")
    assert kernel_cache.source_hash([pkg]) == first
    (pkg / "cli.py").write_text("import pkg.a\nX = 1\n")  # no kernel depends on it
    assert kernel_cache.source_hash([pkg]) == first


def test_an_edit_to_an_inlined_module_recompiles_and_a_revert_finds_the_first_compile(tmp_path: Path) -> None:
    src = tmp_path / "src"
    shutil.copytree(Path(swarm_ta_env.__file__).parent, src / "swarm_ta_env",
                    ignore=shutil.ignore_patterns("__pycache__"))
    cache = tmp_path / "cache"
    comms = src / "swarm_ta_env" / "sim" / "comms.py"
    original = comms.read_text()
    planted = original.replace("fv = mixture_value(land.ftab, x) + noise_f",
                               "fv = 0.5 * mixture_value(land.ftab, x) + noise_f")
    assert planted != original, "the planted edit no longer matches comms.py"

    digest0, folder0 = _rollout(src, cache)
    comms.write_text(planted)
    digest1, folder1 = _rollout(src, cache)
    comms.write_text(original)
    digest2, folder2 = _rollout(src, cache)

    assert digest1 != digest0, "the rollout kept the old compiled measurement after comms.py changed"
    assert folder1 != folder0
    assert (digest2, folder2) == (digest0, folder0)
    assert any(Path(folder0).rglob("*.nbc")), "the first compile was not cached in its folder"
