"""On-disk and in-process cache of Pareto fronts.

A front is stored as one ``.npz`` file named by a SHA-256 hash of everything it depends on
(``front_key``): the cache format version, ``Scenario.key()`` of the noise-free landscape, N,
the method, the method's settings (grid resolution, or NSGA-II pop_size / n_gen / seed, plus
the pymoo version for NSGA-II). The directory is ``$SWARM_TA_CACHE`` or
``~/.cache/swarm-ta-env/pareto``. Files are written to a temporary file in the same directory
and moved into place with ``os.replace`` (atomic on POSIX), so concurrent workers never read
a half-written file; two workers computing the same front both write identical content.
A file that cannot be read is treated as missing and recomputed.
"""

from __future__ import annotations

import hashlib
import json
import os
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from swarm_ta_env.files import atomic_path
from swarm_ta_env.pareto.front import ErrorBound, ParetoFront
from swarm_ta_env.scenarios import Scenario

FORMAT_VERSION = 1
ENV_VAR = "SWARM_TA_CACHE"

_MEMO: dict[str, ParetoFront] = {}


def cache_dir() -> Path:
    """``$SWARM_TA_CACHE`` if set (and non-empty), else ``~/.cache/swarm-ta-env/pareto``."""
    env = os.environ.get(ENV_VAR)
    return Path(env).expanduser() if env else Path.home() / ".cache" / "swarm-ta-env" / "pareto"


def front_key(scenario: Scenario, n_robots: int, method: str, settings: Mapping[str, Any]) -> str:
    """Hex SHA-256 of the JSON of (format version, landscape key, N, method, settings)."""
    payload = json.dumps({"format": FORMAT_VERSION, "landscape": scenario.with_noise(0.0).key(),
                          "n_robots": int(n_robots), "method": method, "settings": dict(settings)},
                         sort_keys=True)
    return hashlib.sha256(payload.encode()).hexdigest()


def cache_path(key: str) -> Path:
    """Where the front with this key is stored."""
    return cache_dir() / f"front-{key[:32]}.npz"


def save_front(path: Path, front: ParetoFront, key: str = "") -> None:
    """Write ``front`` to ``path`` atomically (temporary file + ``os.replace``)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays: dict[str, np.ndarray] = {
        "local": front.local, "global": front.global_,
        "meta": np.array(front.meta_json()), "key": np.array(key)}
    if front.genomes is not None:
        arrays["genomes"] = front.genomes
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:  # mode 0644: a cache shared by users
        np.savez(fh, **arrays)


def load_front(path: Path, key: str = "") -> ParetoFront | None:
    """The front stored at ``path``, or None if missing, unreadable or stored for another key."""
    try:
        with np.load(path, allow_pickle=False) as data:
            if key and str(data["key"]) != key:
                return None
            meta = json.loads(str(data["meta"]))
            genomes = data["genomes"] if "genomes" in data.files else None
            bound = meta["error_bound"]
            return ParetoFront(data["local"], data["global"], meta["method"], int(meta["n_robots"]),
                               meta["settings"], genomes, None if bound is None else ErrorBound(*bound),
                               meta["scenario"])
    except (OSError, KeyError, ValueError, zipfile.BadZipFile, json.JSONDecodeError):
        return None


def cached_front(key: str, compute: Callable[[], ParetoFront], use_disk: bool = True) -> ParetoFront:
    """The front for ``key``: from the in-process memo, else from disk, else ``compute()``
    (then stored in both)."""
    front = _MEMO.get(key)
    if front is not None:
        return front
    path = cache_path(key)
    front = load_front(path, key) if use_disk else None
    if front is None:
        front = compute()
        if use_disk:
            save_front(path, front, key)
    _MEMO[key] = front
    return front


def clear_memo() -> None:
    """Forget the in-process memo (the disk cache stays)."""
    _MEMO.clear()
