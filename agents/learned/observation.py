"""The learned policies' observation and action: ONE encoder for training and evaluation.

A robot sees only what a real robot knows at its control loop (SPEC section 2): its own
genome x_n, the Pi_n it has just measured, the (x, Pi) of its own last ``history`` loops
(remembered by the robot itself), and the inbox (M messages (x_m, Pi_m, y_m, rho_m) of
distinct neighbours). It never sees the swarm mean xbar, the weight w, positions or any
robot it has not heard from. :func:`encode_batch` builds the fixed-size float32 vector from
the arrays of a :class:`agents.base.LoopView`; the SB3 adapter (training, sync mode) and
:class:`agents.learned.policy.LearnedPolicy` (evaluation, any mode) both call it.

Features, in order (``feature_names``), all dimensionless; "nb" = the M inbox messages,
and every nb feature is 0 when M = 0::

    x, pi                              own genome and own Pi at this loop
    dx_h, dpi_h  (h = 1 .. history)    x - x(h loops ago), pi - Pi(h loops ago); 0 while
                                       the robot has fewer than h earlier loops
    history_fill                       earlier loops remembered / history, in [0, 1]
    m_norm                             M / m_scale
    has_nb                             1 if M > 0
    nb_pi_mean-pi, nb_pi_max-pi, nb_pi_min-pi
    nb_x_mean-x, nb_x_std
    nb_x_pi_weighted-x                 sum(max(Pi_m, 0) x_m) / sum(max(Pi_m, 0)) - x
                                       (plain mean when every Pi_m <= 0)
    nb_best_x-x                        x of the neighbour with the largest Pi_m (the mean x
                                       over exact ties, so the encoding stays invariant)
    nb_frac_y_pos                      fraction of messages with y_m >= 0

Every inbox feature is a symmetric function of the messages, so the encoding does not depend
on the order of the inbox slots (tested). The action is a Box in [-1, 1]^1 (:class:`ActionSettings`):
``"delta"`` (default) x_new = clip(x + delta_scale * a, 0, 1); ``"absolute"`` x_new = (a + 1) / 2.
Learned policies leave the message fields at y = +1, rho = 0 (they carry no learned message).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numba import njit, prange

from swarm_ta_env.config import check_choice, check_range
from swarm_ta_env.sim import layout as L

ACTION_MODES = ("delta", "absolute")
N_NB_FEATURES = 9  # has_nb and the eight neighbour summaries


@dataclass(frozen=True)
class ObservationSettings:
    """How the observation is built.

    Attributes:
        history: earlier loops of its own (x, Pi) a robot remembers (0 .. 8).
        m_scale: M is divided by this (messages); about the inbox size one expects.
    """

    history: int = 2
    m_scale: float = 10.0

    def __post_init__(self) -> None:
        check_range("history", self.history, 0, 8, integer=True)
        check_range("m_scale", self.m_scale, 0, lo_open=True)
        object.__setattr__(self, "history", int(self.history))
        object.__setattr__(self, "m_scale", float(self.m_scale))

    @property
    def size(self) -> int:
        """Length of the observation vector."""
        return 4 + 2 * self.history + N_NB_FEATURES

    def feature_names(self) -> list[str]:
        """Name of every feature, in order."""
        hist = [f"{k}_{h}" for h in range(1, self.history + 1) for k in ("dx", "dpi")]
        return ["x", "pi", *hist, "history_fill", "m_norm", "has_nb", "nb_pi_mean-pi",
                "nb_pi_max-pi", "nb_pi_min-pi", "nb_x_mean-x", "nb_x_std", "nb_x_pi_weighted-x",
                "nb_best_x-x", "nb_frac_y_pos"]

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (saved with a model)."""
        return asdict(self)


@dataclass(frozen=True)
class ActionSettings:
    """How an action a in [-1, 1] becomes a genome.

    Attributes:
        mode: ``"delta"`` (x_new = clip(x + delta_scale * a, 0, 1)) or ``"absolute"``
            (x_new = (a + 1) / 2).
        delta_scale: the largest genome change per loop in delta mode (genome units).
    """

    mode: str = "delta"
    delta_scale: float = 0.1

    def __post_init__(self) -> None:
        check_choice("action mode", self.mode, ACTION_MODES)
        check_range("delta_scale", self.delta_scale, 0, 1, lo_open=True)
        object.__setattr__(self, "delta_scale", float(self.delta_scale))

    def to_genomes(self, x: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """New genomes (float64, shape of ``x``) from current genomes and actions (same shape)."""
        a = np.clip(np.asarray(actions, dtype=np.float64).reshape(np.shape(x)), -1.0, 1.0)
        if self.mode == "delta":
            return np.clip(np.asarray(x, dtype=np.float64) + self.delta_scale * a, 0.0, 1.0)
        return (a + 1.0) * 0.5

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (saved with a model)."""
        return asdict(self)


class ObservationHistory:
    """Each robot's memory of its own earlier loops: (x, Pi) of the last ``history`` loops,
    most recent first (``values`` float64[B, N, H, 2]) and how many are filled (int32[B, N])."""

    def __init__(self, n_envs: int, n_robots: int, history: int) -> None:
        self.values = np.zeros((n_envs, n_robots, max(history, 1), 2))
        self.count = np.zeros((n_envs, n_robots), dtype=np.int32)
        self.history = int(history)

    def reset(self) -> None:
        """Forget everything (a new episode)."""
        self.values[:] = 0.0
        self.count[:] = 0


@njit(cache=True)
def encode_robot(x: float, pi: float, m: int, msgs: np.ndarray, hist: np.ndarray, hcount: int,
                 history: int, m_scale: float, out: np.ndarray) -> None:
    """Write one robot's observation into ``out`` (float32[size]); ``msgs`` is its inbox
    (float64[C, 4], first ``m`` slots valid), ``hist`` its (x, Pi) memory (float64[H, 2])."""
    out[0] = x
    out[1] = pi
    k = 2
    for h in range(history):
        if h < hcount:
            out[k] = x - hist[h, 0]
            out[k + 1] = pi - hist[h, 1]
        else:
            out[k] = 0.0
            out[k + 1] = 0.0
        k += 2
    out[k] = min(hcount, history) / history if history > 0 else 0.0
    k += 1
    out[k] = m / m_scale
    k += 1
    if m <= 0:
        for j in range(N_NB_FEATURES):
            out[k + j] = 0.0
        return
    out[k] = 1.0
    pmax = -math.inf
    pmin = math.inf
    psum = 0.0
    xsum = 0.0
    wsum = 0.0
    wxsum = 0.0
    ypos = 0.0
    for s in range(m):
        xm = msgs[s, L.M_X]
        pm = msgs[s, L.M_PI]
        psum += pm
        xsum += xm
        pmax = max(pmax, pm)
        pmin = min(pmin, pm)
        if pm > 0.0:
            wsum += pm
            wxsum += pm * xm
        if msgs[s, L.M_Y] >= 0.0:
            ypos += 1.0
    xmean = xsum / m
    var = 0.0
    bsum = 0.0
    bcount = 0
    for s in range(m):
        d = msgs[s, L.M_X] - xmean
        var += d * d
        if msgs[s, L.M_PI] == pmax:
            bsum += msgs[s, L.M_X]
            bcount += 1
    out[k + 1] = psum / m - pi
    out[k + 2] = pmax - pi
    out[k + 3] = pmin - pi
    out[k + 4] = xmean - x
    out[k + 5] = math.sqrt(var / m)
    out[k + 6] = (wxsum / wsum if wsum > 0.0 else xmean) - x
    out[k + 7] = bsum / bcount - x
    out[k + 8] = ypos / m


@njit(cache=True)
def remember(x: float, pi: float, hist: np.ndarray, count: np.ndarray, n: int, history: int) -> None:
    """Push (x, Pi) of this loop into robot ``n``'s memory (``hist`` float64[H, 2])."""
    if history == 0:
        return
    for h in range(history - 1, 0, -1):
        hist[h, 0] = hist[h - 1, 0]
        hist[h, 1] = hist[h - 1, 1]
    hist[0, 0] = x
    hist[0, 1] = pi
    if count[n] < history:
        count[n] += 1


@njit(cache=True, parallel=True)
def encode_batch_kernel(fires, genomes, pi, inbox_n, inbox_msg, hist, hcount, history, m_scale, out):
    for b in prange(genomes.shape[0]):
        for n in range(genomes.shape[1]):
            if not fires[b, n]:
                continue
            encode_robot(genomes[b, n], pi[b, n], inbox_n[b, n], inbox_msg[b, n], hist[b, n],
                         hcount[b, n], history, m_scale, out[b, n])
            remember(genomes[b, n], pi[b, n], hist[b, n], hcount[b], n, history)


def encode_batch(fires: np.ndarray, genomes: np.ndarray, pi: np.ndarray, inbox_count: np.ndarray,
                 inbox_messages: np.ndarray, memory: ObservationHistory,
                 settings: ObservationSettings, out: np.ndarray | None = None) -> np.ndarray:
    """Observations float32[B, N, size] of the firing robots (rows of the others are left as
    they were in ``out``, zeros when it is new), then push each firing robot's (x, Pi) into
    ``memory``. Arrays are those of a :class:`agents.base.LoopView` (fires bool[B, N];
    genomes, pi float64[B, N]; inbox_count int32[B, N]; inbox_messages float64[B, N, C, 4])."""
    B, N = genomes.shape
    if memory.values.shape[:2] != (B, N) or memory.history != settings.history:
        raise ValueError(f"observation memory is for {memory.values.shape[:2]} robots with history "
                         f"{memory.history}, called with {(B, N)} and history {settings.history}")
    if out is None:
        out = np.zeros((B, N, settings.size), dtype=np.float32)
    encode_batch_kernel(np.ascontiguousarray(fires), genomes, pi, inbox_count, inbox_messages,
                        memory.values, memory.count, settings.history, settings.m_scale, out)
    return out
