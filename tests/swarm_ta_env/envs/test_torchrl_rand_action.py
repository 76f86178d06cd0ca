"""The native TorchRL env's own ``rand_action`` (swarm_ta_env/envs/torchrl.py): the same values
as TorchRL's generic path through the action spec, for the same torch generator state."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from tensordict import TensorDict  # noqa: E402
from torchrl.data import Bounded, Composite  # noqa: E402
from torchrl.envs import EnvBase, RewardSum, TransformedEnv  # noqa: E402

from swarm_ta_env.torchrl import make_env  # noqa: E402

pytestmark = pytest.mark.usefixtures("one_numba_thread")
SMALL = {"n_robots": 5, "duration_s": 0.2}
KEY = ("robots", "action")


@pytest.mark.parametrize("kwargs", [{}, {"dtype": np.float64, "action_mode": "raw"},
                                    {"action_mode": "raw", "rho_limit": 0.1}])
def test_rand_action_draws_what_the_spec_and_the_generic_path_draw(kwargs):
    env = make_env(3, **SMALL, **kwargs, seed=0)
    spec = env.full_action_spec[KEY]
    for seed in range(5):
        torch.manual_seed(seed)
        ours = env.rand_action()[KEY]
        torch.manual_seed(seed)
        generic = EnvBase.rand_action(env)[KEY]
        torch.manual_seed(seed)
        from_spec = env.full_action_spec.rand()[KEY]
        assert ours.dtype == spec.dtype and ours.shape == spec.shape
        assert torch.equal(ours, generic) and torch.equal(ours, from_spec)
        assert spec.is_in(ours)
    # uniform over each component's own interval: over 3 x 5 x 200 draws per component the
    # mean is within 4 standard errors of the midpoint (a draw on [0, 1] left unscaled, or a
    # component given another one's bounds, is off by far more)
    draws = torch.stack([env.rand_action()[KEY] for _ in range(200)]).reshape(-1, 3).double()
    low, high = spec.space.low[0, 0].double(), spec.space.high[0, 0].double()
    se = (high - low) / np.sqrt(12 * draws.shape[0])
    assert torch.all((draws.mean(0) - (low + high) / 2).abs() < 4 * se)
    assert torch.all(draws.min(0).values >= low) and torch.all(draws.max(0).values <= high)


def test_rand_action_writes_into_the_given_tensordict_and_keeps_its_other_keys():
    env = make_env(2, **SMALL, seed=0)
    td = env.reset()
    obs = td["robots", "observation"].clone()
    out = env.rand_action(td)
    assert out is td and torch.equal(td["robots", "observation"], obs)
    assert td["robots"].batch_size == torch.Size([2, 5])
    fresh = env.rand_action()
    assert isinstance(fresh, TensorDict) and fresh.batch_size == env.batch_size
    assert fresh["robots"].batch_size == torch.Size([2, 5]) and set(fresh.keys(True, True)) == {KEY}


def test_rand_action_follows_a_replaced_action_spec():
    env = make_env(2, **SMALL, seed=0)
    env.rand_action()  # fills the bounds cache with the old spec's
    lo = torch.full((2, 5, 3), 0.25)
    env.full_action_spec = Composite(
        {"robots": Composite({"action": Bounded(low=lo, high=lo + 0.5, shape=(2, 5, 3))},
                             shape=(2, 5))}, shape=(2,))
    a = env.rand_action()[KEY]
    assert a.min() >= 0.25 and a.max() <= 0.75 and a.min() < 0.3  # not the old [-1, 1]
    torch.manual_seed(1)
    ours = env.rand_action()[KEY]
    torch.manual_seed(1)
    assert torch.equal(ours, env.full_action_spec.rand()[KEY])


def test_rollout_without_a_policy_through_a_transform_that_keeps_the_actions():
    env = TransformedEnv(make_env(2, **SMALL, seed=0),
                         RewardSum(in_keys=[("robots", "reward")], out_keys=[("robots", "episode_reward")]))
    td = env.rollout(4)
    assert td[KEY].shape == (2, 4, 5, 3) and env.full_action_spec[KEY].is_in(td[KEY][:, 0])
    assert not torch.equal(td[KEY][:, 0], td[KEY][:, 1])  # a new draw every step


def test_readme_workaround_for_a_transform_that_changes_the_actions():
    # TorchRL refuses an overridden rand_action under a transform that changes the action spec
    # (here: discrete actions); the README's way out, a RandomPolicy of the transformed spec,
    # must give in-space actions of the new kind
    from torchrl.envs.transforms import ActionDiscretizer
    from torchrl.envs.utils import RandomPolicy

    env = TransformedEnv(make_env(2, **SMALL, seed=0),
                         ActionDiscretizer(num_intervals=4, action_key=KEY))
    with pytest.raises(RuntimeError, match="rand_action"):
        env.rand_action()
    td = env.rollout(3, RandomPolicy(env.full_action_spec))
    assert td[KEY].shape[:2] == (2, 3) and not torch.is_floating_point(td[KEY])
    assert env.full_action_spec[KEY].is_in(td[KEY][:, 0])
