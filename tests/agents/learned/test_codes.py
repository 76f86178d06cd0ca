"""Per-robot codes (agents.learned.codes) and the non-shared actor: what lets robots that run
one policy act differently."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from agents.learned.codes import code_length, draw_codes
from agents.learned.marl.features import FeatureSettings
from agents.learned.marl.networks import ActorNet, NetSettings

N = 20


def test_even_codes_are_a_permutation_of_evenly_spaced_values() -> None:
    even = (np.arange(N) + 0.5) / N
    c = draw_codes("even", np.random.default_rng([7, 0xC0DE]), N)
    assert c.shape == (N, 1)
    np.testing.assert_allclose(np.sort(c[:, 0]), even.astype(np.float32))
    again = draw_codes("even", np.random.default_rng([7, 0xC0DE]), N)
    np.testing.assert_array_equal(c, again)  # same seed, same permutation
    other = draw_codes("even", np.random.default_rng([8, 0xC0DE]), N)
    assert not np.array_equal(c, other)
    # "code < c" picks exactly round(c N) robots, unlike a random code
    assert int((c[:, 0] < 0.7).sum()) == 14


def test_code_lengths_and_onehot() -> None:
    assert [code_length(k, N, 3) for k in ("none", "random", "even", "onehot")] == [0, 3, 1, N]
    np.testing.assert_array_equal(draw_codes("onehot", np.random.default_rng(0), 4), np.eye(4))
    with pytest.raises(ValueError, match=r"code kind must be one of .*got 'hash'"):
        code_length("hash", N)


def test_training_env_draws_even_codes_per_env_reproducibly() -> None:
    pytest.importorskip("torchrl")
    from agents.learned.marl.envs import make_train_env
    from swarm_ta_env.config import WorldConfig

    feats = FeatureSettings(messages=False, code_dim=1, code_kind="even")
    world = WorldConfig(control="sync", duration_s=2.0)
    codes = []
    for _ in range(2):
        env = make_train_env(3, "scenario2", 0.5, world=world, seed=11, features=feats)
        td = env.reset()
        codes.append(td["robots", "code"].numpy())
    assert codes[0].shape == (3, N, 1)
    for b in range(3):
        np.testing.assert_allclose(np.sort(codes[0][b, :, 0]), ((np.arange(N) + 0.5) / N).astype(np.float32))
    np.testing.assert_array_equal(codes[0], codes[1])
    assert not np.array_equal(codes[0][0], codes[0][1])  # each env its own permutation


def test_policy_in_the_common_loop_draws_even_codes() -> None:
    pytest.importorskip("torchrl")
    from agents.learned.marl.policy import TorchRLPolicy

    actor = ActorNet(FeatureSettings(messages=False, code_dim=1, code_kind="even"), NetSettings())
    pol = TorchRLPolicy(actor, rho_scale=5.0)
    pol.reset(2, N, [3, 4])
    for b in range(2):
        np.testing.assert_allclose(np.sort(pol.codes[b, :, 0]), ((np.arange(N) + 0.5) / N).astype(np.float32))
    first = pol.codes.copy()
    pol.reset(2, N, [3, 4])
    np.testing.assert_array_equal(pol.codes, first)


def test_non_shared_actor_holds_n_parameter_sets_and_splits_identical_robots() -> None:
    feats = FeatureSettings(messages=False)
    torch.manual_seed(0)
    unshared = ActorNet(feats, NetSettings(share_params=False, n_agents=N))
    shapes = {k: tuple(v.shape) for k, v in unshared.named_parameters() if k != "log_std"}
    assert all(s[0] == N for s in shapes.values())  # one parameter set per robot
    x = torch.zeros(2, N, feats.size)
    x[..., 0] = 0.2  # every robot sees the same features
    loc, _ = unshared(x)
    assert loc[0, :, 0].unique().numel() == N  # ... and each acts differently
    with torch.no_grad():  # a robot's own parameters move only its own action
        unshared.mlp.params["4"]["bias"][3] += 1.0
    loc2, _ = unshared(x)
    changed = (loc2 - loc).abs()[0, :, 0] > 1e-6
    assert changed.tolist() == [i == 3 for i in range(N)]
    shared = ActorNet(feats, NetSettings())
    loc_s, _ = shared(x)
    assert loc_s[0, :, 0].unique().numel() == 1
    with pytest.raises(ValueError, match="n_agents >= 1"):
        NetSettings(share_params=False)
