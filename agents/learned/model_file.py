"""What a saved learned model is: an SB3 model zip with this project's settings inside.

Shared by :mod:`agents.learned.train` (writes it) and :mod:`agents.learned.policy` (loads it);
neither imports the other. Light: stable-baselines3 (and torch) load only in :func:`sb3_class`.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

METADATA_ENTRY = "swarm_ta_learned.json"
METADATA_VERSION = 1
ALGORITHM_NAMES = ("ppo", "sac")  # the SB3 algorithms ``swarm-ta train --algo`` offers


def sb3_class(algo: str) -> Any:
    """The stable-baselines3 class of ``algo`` (one of :data:`ALGORITHM_NAMES`); imports SB3."""
    if algo not in ALGORITHM_NAMES:
        raise ValueError(f"algo must be one of {', '.join(ALGORITHM_NAMES)}, got {algo!r}")
    from stable_baselines3 import PPO, SAC

    return {"ppo": PPO, "sac": SAC}[algo]


def write_metadata(path: str | Path, metadata: dict[str, Any]) -> None:
    """Store ``metadata`` (JSON-serialisable) inside the saved model zip at ``path``."""
    with zipfile.ZipFile(path, "a") as archive:
        if METADATA_ENTRY in archive.namelist():
            raise ValueError(f"{path} already holds {METADATA_ENTRY}; save the model afresh")
        archive.writestr(METADATA_ENTRY, json.dumps({"version": METADATA_VERSION, **metadata}, indent=2))


def read_metadata(path: str | Path) -> dict[str, Any]:
    """The settings saved inside a model zip by :func:`write_metadata`."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"model file {str(path)!r} does not exist")
    try:
        with zipfile.ZipFile(path) as archive:
            if METADATA_ENTRY not in archive.namelist():
                raise ValueError(f"{path} is not a swarm-ta model (no {METADATA_ENTRY}); train it "
                                 "with swarm-ta train")
            return json.loads(archive.read(METADATA_ENTRY))
    except zipfile.BadZipFile as exc:
        raise ValueError(f"{path} is not a model zip file: {exc}") from exc
