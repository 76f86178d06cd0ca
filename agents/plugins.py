"""User policies as plug-ins: ``package.module:factory`` strings and the ``swarm_ta.policies``
entry-point group.

A plug-in is a *factory*: any callable that returns a :class:`agents.base.Policy`. It is named

- by its import path, ``"package.module:factory"`` (``factory`` may be dotted,
  ``"pkg.mod:Class.build"``), wherever an algorithm name is accepted (``swarm-ta run``,
  ``animate``, ``benchmark``, experiment TOML files, :func:`agents.registry.make_policy`); or
- by a short name that an installed distribution registers in its ``pyproject.toml``::

      [project.entry-points."swarm_ta.policies"]
      my_policy = "my_package.policies:make_my_policy"

A module is looked up on ``sys.path`` and then in the current working directory (as ``python
-m`` would). A factory may build on the built-in policies (``from agents.registry import make_policy``).
The built-in names win over an entry point of the same name. From the command line and TOML
files the factory is called with no arguments (configure it in code, or register several
names); :func:`make_plugin_policy` forwards keyword arguments from Python.

Loading a plug-in imports and runs its code, exactly like unpickling an ``sb3:`` model file:
load only what you trust.

Every failure (no such module, no such attribute, not callable, a factory that raises or
returns something other than a Policy, an unknown or ambiguous entry-point name) raises a
one-line ``ValueError`` naming the algorithm string and what is wrong; the ``swarm-ta``
dispatcher turns it into exit status 2.

This module imports :mod:`agents.base` only (never :mod:`agents.registry`), so a plug-in that
imports the registry creates no import cycle; the registry imports this module lazily.
"""

from __future__ import annotations

import importlib
import os
import re
import sys
from collections.abc import Callable
from importlib import metadata
from typing import Any

from agents.base import Policy

ENTRY_POINT_GROUP = "swarm_ta.policies"
SB3_PREFIX = "sb3:"  # the same prefix as agents.registry.SB3_PREFIX (not imported: no cycle)
_IDENT = r"[A-Za-z_][A-Za-z0-9_]*"
_SPEC_RE = re.compile(rf"^({_IDENT}(?:\.{_IDENT})*):({_IDENT}(?:\.{_IDENT})*)$")


def is_plugin_spec(name: object) -> bool:
    """True if ``name`` has the form ``package.module:attribute`` (checked by syntax only,
    nothing is imported; ``sb3:MODEL.zip`` is not a plug-in)."""
    return (isinstance(name, str) and not name.startswith(SB3_PREFIX)
            and _SPEC_RE.match(name) is not None)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def entry_point_specs() -> dict[str, str]:
    """Names registered in the ``swarm_ta.policies`` group -> their ``module:factory`` value
    (several distributions registering one name with different values is an error at use)."""
    out: dict[str, str] = {}
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        out.setdefault(ep.name, ep.value)
    return out


def _entry_point(name: str) -> metadata.EntryPoint | None:
    found = [ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP) if ep.name == name]
    if not found:
        return None
    values = sorted({ep.value for ep in found})
    if len(values) > 1:
        raise ValueError(f"algorithm {name!r}: entry point group {ENTRY_POINT_GROUP!r} registers it "
                         f"several times with different factories ({', '.join(values)}); "
                         "name one as package.module:factory instead")
    return found[0]


def is_plugin_name(name: object) -> bool:
    """True if ``name`` is a ``module:factory`` spec or a registered entry-point name."""
    if not isinstance(name, str):
        return False
    return is_plugin_spec(name) or any(
        ep.name == name for ep in metadata.entry_points(group=ENTRY_POINT_GROUP))


def _search_working_directory() -> None:
    """Let ``swarm-ta --algorithm my_module:make`` find ``my_module.py`` in the current folder:
    the console script's sys.path does not hold it (``python -m`` does). Appended last, so it
    never shadows an installed package."""
    cwd = os.getcwd()
    if cwd not in sys.path and "" not in sys.path:
        sys.path.append(cwd)


def load_factory(spec: str) -> Callable[..., Any]:
    """The factory named by ``"package.module:attribute"`` (imports the module)."""
    m = _SPEC_RE.match(spec) if isinstance(spec, str) else None
    if m is None:
        raise ValueError(f"algorithm {spec!r} is not of the form package.module:factory")
    module_name, attr_path = m.groups()
    _search_working_directory()
    try:
        obj: Any = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        missing = exc.name or module_name
        if missing == module_name or module_name.startswith(missing + "."):
            raise ValueError(f"algorithm {spec!r}: no module named {missing!r}") from exc
        raise ValueError(f"algorithm {spec!r}: module {module_name!r} needs the missing module "
                         f"{missing!r}") from exc
    except Exception as exc:
        raise ValueError(f"algorithm {spec!r}: importing module {module_name!r} failed: "
                         f"{_one_line(exc)}") from exc
    walked = module_name
    for part in attr_path.split("."):
        if not hasattr(obj, part):
            what = f"module {walked!r}" if walked == module_name else repr(walked)
            raise ValueError(f"algorithm {spec!r}: {what} has no attribute {part!r}")
        obj = getattr(obj, part)
        walked += (":" if walked == module_name else ".") + part
    if not callable(obj):
        raise ValueError(f"algorithm {spec!r}: {attr_path!r} is not callable (it is of type "
                         f"{type(obj).__name__}); name a function or class that returns a Policy")
    return obj


def resolve_factory(name: str) -> tuple[str, Callable[..., Any]]:
    """(import spec, factory) of a plug-in: a ``module:factory`` spec, else an entry-point
    name; ValueError if it is neither."""
    if is_plugin_spec(name):
        return name, load_factory(name)
    ep = _entry_point(name)
    if ep is None:
        raise ValueError(f"algorithm {name!r}: no such plug-in (not package.module:factory, and no "
                         f"entry point of that name in group {ENTRY_POINT_GROUP!r})")
    try:
        return ep.value, load_factory(ep.value)
    except ValueError as exc:
        raise ValueError(f"algorithm {name!r} (entry point {ENTRY_POINT_GROUP}:{name} = "
                         f"{ep.value!r}): {str(exc).split(': ', 1)[-1]}") from exc.__cause__


def make_plugin_policy(name: str, **kwargs: Any) -> Policy:
    """Call the plug-in factory ``name`` (spec or entry-point name) with ``kwargs`` and check
    that it returned a :class:`Policy`."""
    spec, factory = resolve_factory(name)
    label = name if spec == name else f"{name} ({spec})"
    try:
        policy = factory(**kwargs)
    except Exception as exc:
        raise ValueError(f"algorithm {label!r}: the factory raised {_one_line(exc)}") from exc
    if not isinstance(policy, Policy):
        raise ValueError(f"algorithm {label!r}: the factory returned {type(policy).__module__}."
                         f"{type(policy).__qualname__}, not an agents.base.Policy")
    return policy
