"""The evolved network: its settings, flat parameter layout and batched forward pass (numpy).

One hidden layer of tanh units on a robot's F local features, output a residual on its own
genome (see :mod:`.policy` for the inputs)::

    z     = atanh(clip(2 x - 1, -0.995, 0.995))
    d     = w2 . tanh(W1^T feats + b1) + b2
    x_new = (tanh(z + d) + 1) / 2

A flat parameter vector is W1 (F x H, row-major: feature-major), then b1 (H), w2 (H), b2 (1).
Light to import (numpy only; torch loads when the feature list is first asked for).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from agents.learned.codes import code_length
from swarm_ta_env.config import check_choice, check_range

if TYPE_CHECKING:
    from agents.learned.marl.features import FeatureSettings

CODE_KINDS = ("none", "even", "random")  # per-robot codes a neuroevolved network may take
GENOME_CLIP = 0.995  # |2 x - 1| is clipped to this before atanh (keeps z finite)
MAX_HIDDEN = 256


@dataclass(frozen=True)
class NetworkSettings:
    """The evolved network's shape (saved with a model).

    Attributes:
        code: the per-robot code, one of :data:`CODE_KINDS` ("none": no code input).
        hidden: tanh units of the one hidden layer, in [1, 256].
    """

    code: str = "none"
    hidden: int = 16

    def __post_init__(self) -> None:
        check_choice("code", self.code, CODE_KINDS)
        check_range("hidden", self.hidden, 1, MAX_HIDDEN, integer=True)

    @property
    def code_dim(self) -> int:
        """Length of one robot's code (0, or 1 for ``even`` and ``random``)."""
        return code_length(self.code, 1)

    def features(self) -> FeatureSettings:
        """The input features: the MAPPO actor's genome-only features plus the code."""
        from agents.learned.marl.features import FeatureSettings  # imports torch

        kind = {} if self.code == "none" else {"code_kind": self.code}
        return FeatureSettings(messages=False, code_dim=self.code_dim, **kind)

    @property
    def n_inputs(self) -> int:
        """Number of input features F."""
        return self.features().size

    @property
    def n_params(self) -> int:
        """Length of one flat parameter vector: F H (W1) + H (b1) + H (w2) + 1 (b2)."""
        F, H = self.n_inputs, int(self.hidden)
        return F * H + 2 * H + 1

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (saved with a model)."""
        return asdict(self)


def unpack(theta: np.ndarray, settings: NetworkSettings) -> tuple[np.ndarray, ...]:
    """Split float[P, n_params] flat vectors into (W1 [P, F, H], b1 [P, H], w2 [P, H],
    b2 [P]); the flat layout is W1 row-major (feature-major), then b1, w2, b2."""
    theta = np.asarray(theta, dtype=np.float64)
    F, H = settings.n_inputs, int(settings.hidden)
    if theta.ndim != 2 or theta.shape[1] != settings.n_params:
        raise ValueError(f"weights must have shape [P, {settings.n_params}] for {F} inputs and "
                         f"{H} hidden units, got {list(theta.shape)}")
    if not np.all(np.isfinite(theta)):
        raise ValueError("weights must be finite numbers")
    P = theta.shape[0]
    W1 = theta[:, :F * H].reshape(P, F, H)
    b1 = theta[:, F * H:F * H + H]
    w2 = theta[:, F * H + H:F * H + 2 * H]
    b2 = theta[:, F * H + 2 * H]
    return W1, b1, w2, b2


def genome_update(x: np.ndarray, feats: np.ndarray, params: tuple[np.ndarray, ...],
                  candidate: np.ndarray) -> np.ndarray:
    """New genomes float64[k] in (0, 1) of k robots with genomes ``x`` [k], features
    ``feats`` [k, F] and candidate indices ``candidate`` [k] into ``params`` (from
    :func:`unpack`); see the module docstring for the formula."""
    W1, b1, w2, b2 = params
    h = np.tanh(np.einsum("kf,kfh->kh", feats, W1[candidate]) + b1[candidate])
    d = np.einsum("kh,kh->k", h, w2[candidate]) + b2[candidate]
    z = np.arctanh(np.clip(2.0 * x - 1.0, -GENOME_CLIP, GENOME_CLIP))
    return (np.tanh(z + d) + 1.0) * 0.5
