"""Policies by name: every controller, made by :func:`make_policy`.

``make_policy("biobjective_ee", sigma_exp=0.05)``; ``make_policy("sb3:model.zip")`` loads a
trained stable-baselines3 model (needs the ``rl`` extra); ``make_policy("torchrl:model.pt")`` a
MAPPO / IPPO model of :mod:`agents.learned.marl` (needs the ``marl`` extra);
``make_policy("cmaes:model.npz")`` a CMA-ES neuroevolved network of :mod:`agents.learned.neuroevo`
(needs the ``marl`` extra and ``cma``); any other name is a
user plug-in, ``"package.module:factory"`` or a name registered in the ``swarm_ta.policies``
entry-point group (:mod:`agents.plugins`; loading one runs its code). The rule-based algorithms
are listed once, in :data:`agents.rule_based.RULES`; ``POLICIES`` and ``PAPER_ALGORITHMS``
derive from it.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any

from agents.base import Policy
from agents.rule_based import PAPER_ALGORITHMS, RULES, RuleBasedPolicy

# every rule-based algorithm of agents.rule_based.RULES, by name
POLICIES: dict[str, Callable[..., Policy]] = {name: partial(RuleBasedPolicy, name) for name in RULES}
SB3_PREFIX = "sb3:"
TORCHRL_PREFIX = "torchrl:"
CMAES_PREFIX = "cmaes:"
__all__ = ["CMAES_PREFIX", "PAPER_ALGORITHMS", "POLICIES", "SB3_PREFIX", "TORCHRL_PREFIX", "make_policy",
           "policy_names"]


def policy_names() -> list[str]:
    """Every name :func:`make_policy` accepts (plus ``sb3:PATH``)."""
    return list(POLICIES)


def make_policy(name: str | Policy, **kwargs: Any) -> Policy:
    """A fresh policy by name (or pass a :class:`Policy` through, without kwargs)."""
    if isinstance(name, Policy):
        if kwargs:
            raise ValueError("policy options cannot be applied to an already built policy")
        return name
    if isinstance(name, str) and name.startswith(SB3_PREFIX):
        from agents.learned.policy import load_sb3_policy  # optional extra

        return load_sb3_policy(name[len(SB3_PREFIX):], **kwargs)
    if isinstance(name, str) and name.startswith(TORCHRL_PREFIX):
        from agents.learned.marl.policy import load_torchrl_policy  # optional marl extra

        return load_torchrl_policy(name[len(TORCHRL_PREFIX):], **kwargs)
    if isinstance(name, str) and name.startswith(CMAES_PREFIX):
        from agents.learned.neuroevo.policy import load_cmaes_policy  # optional marl extra

        return load_cmaes_policy(name[len(CMAES_PREFIX):], **kwargs)
    if name not in POLICIES:
        # plug-ins: imported here, not at module level (a plug-in may import this module)
        from agents.plugins import is_plugin_name, make_plugin_policy

        if isinstance(name, str) and is_plugin_name(name):
            return make_plugin_policy(name, **kwargs)
        raise ValueError(f"unknown algorithm {name!r}; known: {', '.join(POLICIES)}, sb3:MODEL.zip, "
                         "torchrl:MODEL.pt, cmaes:MODEL.npz, package.module:factory, or a swarm_ta.policies "
                         "entry-point name")
    return POLICIES[name](**kwargs)
