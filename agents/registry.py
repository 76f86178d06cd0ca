"""Policies by name: the one explicit table of every controller.

``make_policy("biobjective_ee", sigma_exp=0.05)``; ``make_policy("sb3:model.zip")`` loads a
trained stable-baselines3 model (needs the ``rl`` extra); ``make_policy("torchrl:model.pt")`` a
MAPPO / IPPO model of :mod:`agents.learned.marl` (needs the ``marl`` extra).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any

from agents.base import Policy
from agents.rule_based import RuleBasedPolicy

POLICIES: dict[str, Callable[..., Policy]] = {
    "individual_random_walk": partial(RuleBasedPolicy, "individual_random_walk"),
    "baseline_ee": partial(RuleBasedPolicy, "baseline_ee"),
    "affinity_ee": partial(RuleBasedPolicy, "affinity_ee"),
    "biobjective_ee": partial(RuleBasedPolicy, "biobjective_ee"),
    "random": partial(RuleBasedPolicy, "random"),
    "static": partial(RuleBasedPolicy, "static"),
}
PAPER_ALGORITHMS = ("individual_random_walk", "baseline_ee", "affinity_ee", "biobjective_ee")
SB3_PREFIX = "sb3:"
TORCHRL_PREFIX = "torchrl:"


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
    if name not in POLICIES:
        raise ValueError(f"unknown algorithm {name!r}; known: {', '.join(POLICIES)}, or sb3:MODEL.zip, "
                         "torchrl:MODEL.pt")
    return POLICIES[name](**kwargs)
