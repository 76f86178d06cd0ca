"""Per-robot codes: what lets identical robots that share one policy act differently.

A shared policy maps equal inputs to equal actions, so a swarm of identical robots at a
consensus can only split if something in their inputs differs (Terry et al. 2020, agent
indication). Each kind below adds a constant per-robot input drawn at reset and kept for the
episode:

==========  =======  ===========================================================================
kind        length   value of robot n
==========  =======  ===========================================================================
``none``    0        (nothing)
``random``  dim      uniform in [-1, 1]^dim, independent per robot (a fraction of robots with a
                     code below c is Binomial(N, c) / N: group sizes are miscounted at random)
``even``    1        (k + 0.5) / N for k = position of n in a random permutation drawn at reset:
                     the codes are evenly spaced in (0, 1), so "code < c" picks round(c N) robots
``onehot``  N        e_n, the one-hot robot index (fixed; needs the same N in training and use)
==========  =======  ===========================================================================

:func:`draw_codes` is the one definition, used by the training env's transform and by the
policies in the common loop, so a model sees the same kind of code in both.
"""

from __future__ import annotations

import numpy as np

CODE_KINDS = ("none", "random", "even", "onehot")


def code_length(kind: str, n_robots: int, dim: int = 1) -> int:
    """Length of one robot's code of ``kind`` (``dim`` is the random code's length)."""
    if kind not in CODE_KINDS:
        raise ValueError(f"code kind must be one of {', '.join(CODE_KINDS)}, got {kind!r}")
    return {"none": 0, "random": int(dim), "even": 1, "onehot": int(n_robots)}[kind]


def draw_codes(kind: str, rng: np.random.Generator, n_robots: int, dim: int = 1) -> np.ndarray:
    """float32[N, code_length] codes of one episode (see the module table); ``rng`` is used
    only by ``random`` (N x dim uniforms) and ``even`` (one permutation of N)."""
    n = code_length(kind, n_robots, dim)
    if kind == "random":
        return rng.uniform(-1.0, 1.0, (n_robots, n)).astype(np.float32)
    if kind == "even":
        codes = np.empty((n_robots, 1), dtype=np.float32)
        codes[rng.permutation(n_robots), 0] = (np.arange(n_robots) + 0.5) / n_robots
        return codes
    if kind == "onehot":
        return np.eye(n_robots, dtype=np.float32)
    return np.zeros((n_robots, 0), dtype=np.float32)
