"""The MARL actor's input: fixed, permutation-invariant features of ONE robot's observation.

The native TorchRL env (and the PettingZoo env) give every robot a flat observation
``[x, pi, y, rho, acting, M, slot_1, ..., slot_S]``, each slot ``(x_m, Pi_m, y_m, rho_m,
valid)`` of one distinct neighbour heard in this loop, in order of first arrival
(:data:`OWN_FIELDS`, :data:`SLOT_FIELDS`). An MLP on the raw slots would depend on their
order and would see mostly zero padding, so the actor first maps the observation to
symmetric summaries of the inbox (:class:`LocalFeatures`, no learned weights, the same
function in training and evaluation). Everything here is local: the robot's own fields and
what its neighbours told it; never the swarm mean genome, w, positions or the global state.

Features (``feature_names``), dimensionless, every neighbour summary 0 when M = 0::

    x2 = 2 x - 1, pi, m_norm = M / m_scale, has_nb
    nb_pi_mean-pi, nb_pi_max-pi, nb_pi_min-pi     Pi of the neighbours relative to own Pi
    nb_x_mean-x, nb_x_std, nb_best_x-x            genomes relative to own (best = largest Pi_m,
                                                  mean over exact ties)
    nb_x_piw-x                                    sum(max(Pi_m, 0) x_m) / sum(max(Pi_m, 0)) - x
  with messages (``messages=True``) also:
    y, rho_n = rho / rho_scale (own message fields, clipped to [-1, 1] like the action)
    nb_frac_same_y                                fraction of neighbours with y_m = y
    nb_rho_mean                                   mean rho_m / rho_scale
    same_x_mean-x, same_pi_max-pi, same_best_x-x  the same summaries over same-y neighbours
    other_x_mean-x, other_pi_max-pi               ... and over the other group
  with ``code_dim`` > 0: the robot's own code of kind ``code_kind`` (drawn at reset; the
  kinds and their lengths are :mod:`agents.learned.codes`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import torch
from torch import nn

from agents.learned.codes import CODE_KINDS
from swarm_ta_env.config import check_choice, check_range

MAX_CODE_DIM = 1024  # a one-hot code is N long

OWN_FIELDS = ("x", "pi", "y", "rho", "acting", "n_neighbours")
SLOT_FIELDS = ("x", "pi", "y", "rho", "valid")
N_OWN, N_SLOT = len(OWN_FIELDS), len(SLOT_FIELDS)
BASE_FEATURES = ("x2", "pi", "m_norm", "has_nb", "nb_pi_mean-pi", "nb_pi_max-pi", "nb_pi_min-pi",
                 "nb_x_mean-x", "nb_x_std", "nb_best_x-x", "nb_x_piw-x")
MESSAGE_FEATURES = ("y", "rho_n", "nb_frac_same_y", "nb_rho_mean", "same_x_mean-x",
                    "same_pi_max-pi", "same_best_x-x", "other_x_mean-x", "other_pi_max-pi")


@dataclass(frozen=True)
class FeatureSettings:
    """What the actor sees (saved with a model).

    Attributes:
        messages: see and set the message fields (y, rho); False: genome only (y = +1, rho = 0).
        code_dim: length of the per-robot code drawn at reset (0: no code); must equal
            :func:`agents.learned.codes.code_length` of ``code_kind`` (1 for ``even``, N for
            ``onehot``).
        code_kind: ``"random"`` (uniform in [-1, 1]^code_dim), ``"even"`` ((k + 0.5) / N over a
            random permutation) or ``"onehot"`` (the robot index); see :mod:`agents.learned.codes`.
        m_scale: M is divided by this (messages).
        rho_scale: rho is divided by this (the env's normalised-action scale of rho).
    """

    messages: bool = True
    code_dim: int = 0
    m_scale: float = 10.0
    rho_scale: float = 1.0
    code_kind: str = "random"

    def __post_init__(self) -> None:
        check_range("code_dim", self.code_dim, 0, MAX_CODE_DIM, integer=True)
        check_choice("code_kind", self.code_kind, tuple(k for k in CODE_KINDS if k != "none"))
        if self.code_kind == "even" and self.code_dim not in (0, 1):
            raise ValueError(f"an even code has length 1, got code_dim {self.code_dim}")
        check_range("m_scale", self.m_scale, 0, lo_open=True)
        check_range("rho_scale", self.rho_scale, 0, lo_open=True)

    @property
    def size(self) -> int:
        """Number of features."""
        return len(self.feature_names())

    def feature_names(self) -> list[str]:
        """Names of the features, in order."""
        names = list(BASE_FEATURES) + (list(MESSAGE_FEATURES) if self.messages else [])
        return names + [f"code_{k}" for k in range(self.code_dim)]

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (saved with a model)."""
        return asdict(self)


def _masked_stats(values: torch.Tensor, mask: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """(mean, max, min, count) of ``values`` [..., S] over ``mask`` [..., S] (0 where empty)."""
    count = mask.sum(-1)
    safe = count.clamp(min=1.0)
    mean = (values * mask).sum(-1) / safe
    big = torch.finfo(values.dtype).max
    vmax = torch.where(mask > 0, values, -big).amax(-1)
    vmin = torch.where(mask > 0, values, big).amin(-1)
    has = count > 0
    zero = torch.zeros_like(mean)
    return mean, torch.where(has, vmax, zero), torch.where(has, vmin, zero), count


def _best_x(xm: torch.Tensor, pm: torch.Tensor, mask: torch.Tensor, pmax: torch.Tensor) -> torch.Tensor:
    """Mean x_m over the masked slots whose Pi_m equals the masked maximum ``pmax`` (0 if none)."""
    best = mask * (pm == pmax.unsqueeze(-1)).to(xm.dtype)
    return (best * xm).sum(-1) / best.sum(-1).clamp(min=1.0)


class LocalFeatures(nn.Module):
    """obs float32[..., D] (+ code [..., code_dim]) -> features float32[..., size]; no weights."""

    def __init__(self, settings: FeatureSettings) -> None:
        super().__init__()
        self.settings = settings

    def forward(self, obs: torch.Tensor, code: torch.Tensor | None = None) -> torch.Tensor:
        s = self.settings
        if (obs.shape[-1] - N_OWN) % N_SLOT != 0 or obs.shape[-1] < N_OWN:
            raise ValueError(f"observation length {obs.shape[-1]} is not {N_OWN} + {N_SLOT} x slots")
        x, pi, y = obs[..., 0], obs[..., 1], obs[..., 2]
        slots = obs[..., N_OWN:].unflatten(-1, (-1, N_SLOT))
        xm, pm, ym, rm, valid = (slots[..., k] for k in range(N_SLOT))
        valid = (valid > 0.5).to(obs.dtype)
        m = valid.sum(-1)
        has = (m > 0).to(obs.dtype)
        dp = pm - pi.unsqueeze(-1)
        dx = xm - x.unsqueeze(-1)
        p_mean, p_max, p_min, _ = _masked_stats(dp, valid)
        x_mean, _, _, _ = _masked_stats(dx, valid)
        x_var = (valid * (dx - x_mean.unsqueeze(-1)) ** 2).sum(-1) / m.clamp(min=1.0)
        pw = valid * pm.clamp(min=0.0)
        piw = torch.where(pw.sum(-1) > 0, (pw * dx).sum(-1) / pw.sum(-1).clamp(min=1e-12), x_mean)
        best = _best_x(dx, dp, valid, p_max) * has
        feats = [2.0 * x - 1.0, pi, m / s.m_scale, has, p_mean, p_max, p_min, x_mean,
                 x_var.clamp(min=0.0).sqrt(), best, piw]
        if s.messages:
            own_y = torch.where(y >= 0, 1.0, -1.0).to(obs.dtype)
            same = valid * ((ym >= 0).to(obs.dtype) == (own_y.unsqueeze(-1) > 0).to(obs.dtype)).to(obs.dtype)
            other = valid - same
            r_mean, _, _, _ = _masked_stats(rm / s.rho_scale, valid)
            sx_mean, _, _, _ = _masked_stats(dx, same)
            _, sp_max, _, n_same = _masked_stats(dp, same)
            ox_mean, _, _, _ = _masked_stats(dx, other)
            _, op_max, _, _ = _masked_stats(dp, other)
            s_best = _best_x(dx, dp, same, sp_max) * (n_same > 0).to(obs.dtype)
            feats += [own_y, (obs[..., 3] / s.rho_scale).clamp(-1.0, 1.0), n_same / m.clamp(min=1.0),
                      r_mean.clamp(-1.0, 1.0), sx_mean, sp_max, s_best, ox_mean, op_max]
        out = torch.stack(feats, dim=-1)
        if s.code_dim:
            if code is None or code.shape[-1] != s.code_dim:
                raise ValueError(f"these features need a code of length {s.code_dim}, got "
                                 f"{None if code is None else tuple(code.shape)}")
            out = torch.cat([out, code.to(out.dtype)], dim=-1)
        return out
