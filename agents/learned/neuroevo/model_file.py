"""What a saved neuroevolved model is: one ``.npz`` of plain arrays, loaded without pickle.

Entries (every one a numpy array; strings are unicode arrays, never objects):

==================  =========================================================================
``format``          :data:`FORMAT` (a tag checked on load)
``version``         :data:`VERSION`
``settings``        a JSON string: the network (code, hidden), the features, the training cell
                    (scenario, w, world, N), CMA-ES options, budget, counts, wall times
``mean_weights``    float64[n_params], the CMA-ES distribution mean at the end
``best_weights``    float64[n_params], the best candidate evaluated (highest team fitness)
``curve_<name>``    float64[generations], the learning curve (see :func:`.train.train_cmaes`)
==================  =========================================================================

:func:`read_model` opens the file with ``np.load(allow_pickle=False)``: loading runs no code.
The weights still decide what the robots do: load only models you trust.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

FORMAT = "swarm-ta-cmaes"
VERSION = 1
WEIGHT_KINDS = ("best", "mean")  # which saved parameter vector a loaded policy runs
CURVE_PREFIX = "curve_"


def model_path(path: str | Path) -> Path:
    """``path`` with ``.npz`` appended when it has another suffix (as ``np.savez`` would)."""
    p = Path(path)
    return p if p.suffix == ".npz" else p.with_name(p.name + ".npz")


def save_model(path: str | Path, *, mean_weights: np.ndarray, best_weights: np.ndarray,
               settings: dict[str, Any], curve: dict[str, np.ndarray]) -> Path:
    """Write a model (atomically: a crash leaves no half-written file) and return its path."""
    from swarm_ta_env.files import atomic_path

    p = model_path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    arrays = {"format": np.array(FORMAT), "version": np.array(VERSION),
              "settings": np.array(json.dumps(settings, sort_keys=True)),
              "mean_weights": np.asarray(mean_weights, dtype=np.float64),
              "best_weights": np.asarray(best_weights, dtype=np.float64),
              **{CURVE_PREFIX + k: np.asarray(v, dtype=np.float64) for k, v in curve.items()}}
    with atomic_path(p) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **arrays)
    return p


def read_model(path: str | Path) -> dict[str, Any]:
    """The contents of a model file: ``settings`` (dict), ``mean_weights``, ``best_weights``
    (float64[n_params]) and ``curve`` (name -> float64[generations]); ValueError when the file
    is missing, not an npz, or not a model of :data:`FORMAT` version :data:`VERSION`."""
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"model file {str(p)!r} does not exist")
    try:
        with np.load(p, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except Exception as exc:  # not a zip, damaged, or an entry that would need pickle
        raise ValueError(f"{p} is not a CMA-ES swarm model (.npz of plain arrays): {exc}") from exc
    if "format" not in arrays or str(arrays["format"]) != FORMAT:
        raise ValueError(f"{p} is not a CMA-ES swarm model (format {FORMAT!r}); train it with "
                         "swarm-ta train-cmaes")
    if int(arrays.get("version", -1)) != VERSION:
        raise ValueError(f"{p} is a {FORMAT} model of version {int(arrays.get('version', -1))}; this "
                         f"code reads version {VERSION}")
    missing = [k for k in ("settings", "mean_weights", "best_weights") if k not in arrays]
    if missing:
        raise ValueError(f"{p} lacks the entries {', '.join(missing)}")
    try:
        settings = json.loads(str(arrays["settings"]))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{p}: its settings are not valid JSON: {exc}") from exc
    curve = {k[len(CURVE_PREFIX):]: v for k, v in arrays.items() if k.startswith(CURVE_PREFIX)}
    return {"settings": settings, "mean_weights": arrays["mean_weights"],
            "best_weights": arrays["best_weights"], "curve": curve}
