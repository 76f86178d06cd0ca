"""The shipped experiment definitions (``defs/<id>.toml``) and the loader of a definition by
id or TOML path. :data:`EXPERIMENT_IDS` (what ``swarm-ta reproduce`` runs, in order) is read
from each file's ``reproduce`` position; the other files are extras (:func:`shipped_ids`).
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from benchmarks.experiments.definitions import _ID_RE, ExperimentDefinition, parse_definition


def load_definition(id_or_path: str | Path) -> ExperimentDefinition:
    """A shipped definition by id (``"w_sweep_s1"``) or a TOML file path."""
    text, source = _definition_text(id_or_path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{source}: not valid TOML ({exc})") from None
    return parse_definition(data, source)


def _shipped_tables() -> dict[str, dict[str, Any]]:
    """The TOML table of every shipped ``defs/<id>.toml``, by id (its file name)."""
    out = {}
    for p in sorted(resources.files("benchmarks.experiments").joinpath("defs").iterdir(),
                    key=lambda p: p.name):
        if p.name.endswith(".toml"):
            data = tomllib.loads(p.read_text())
            if data.get("id") != p.name[:-5]:
                raise ValueError(f"defs/{p.name}: its id {data.get('id')!r} differs from its file name")
            out[p.name[:-5]] = data
    return out


def _reproduction_ids() -> tuple[str, ...]:
    """Ids of the shipped definitions with a ``reproduce`` position, in that order."""
    order = {i: t["reproduce"] for i, t in _shipped_tables().items() if "reproduce" in t}
    if len(set(order.values())) != len(order):
        raise ValueError(f"shipped definitions share a reproduce position: {order}")
    return tuple(sorted(order, key=order.__getitem__))


# the experiments of `swarm-ta reproduce` (SPEC section 7), in order: from defs/, nowhere else
EXPERIMENT_IDS: tuple[str, ...] = _reproduction_ids()


def shipped_ids() -> list[str]:
    """Ids of every shipped definition: the reproduction's (:data:`EXPERIMENT_IDS`), then the
    extras (e.g. ``sigma_sweep_clip``: Table 1 with clipped instead of truncated mutations)."""
    return [*EXPERIMENT_IDS, *(i for i in _shipped_tables() if i not in EXPERIMENT_IDS)]


def _definition_text(id_or_path: str | Path) -> tuple[str, str]:
    name = str(id_or_path)
    if _ID_RE.match(name) and name in shipped_ids():
        return resources.files("benchmarks.experiments").joinpath(f"defs/{name}.toml").read_text(), name
    path = Path(name)
    if not path.is_file():
        raise ValueError(f"{name!r} is neither a shipped experiment id ({', '.join(shipped_ids())}) "
                         "nor an existing TOML file")
    return path.read_text(), str(path)


def builtin_definitions() -> list[ExperimentDefinition]:
    """The experiments of ``swarm-ta reproduce`` (SPEC section 7), in order."""
    return [load_definition(i) for i in EXPERIMENT_IDS]
