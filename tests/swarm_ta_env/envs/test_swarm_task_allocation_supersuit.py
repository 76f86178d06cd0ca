"""SuperSuit's documented SB3 path on swarm_task_allocation_v0 (PettingZoo's SB3 tutorial):
``pettingzoo_env_to_vec_env_v1`` then ``concat_vec_envs_v1(..., base_class="stable_baselines3")``,
which cloudpickles the env into each copy, then stable-baselines3 PPO. Seeded the way the
README says (SuperSuit's vec env has no ``seed()``, so ``PPO(seed=...)`` cannot be used)."""

from __future__ import annotations

import numpy as np
import pytest

ss = pytest.importorskip("supersuit", reason="SuperSuit is not installed (it is in the dev extra)")
pytest.importorskip("stable_baselines3")
torch = pytest.importorskip("torch")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.utils import set_random_seed  # noqa: E402

from swarm_ta_env import swarm_task_allocation_v0 as stav0  # noqa: E402
from swarm_ta_env.envs.encoding import observation_size  # noqa: E402

pytestmark = pytest.mark.usefixtures("one_numba_thread")
N_ROBOTS, COPIES = 4, 2


def supersuit_vec_env(reset_first: bool = False):
    env = stav0.parallel_env(n_robots=N_ROBOTS, max_cycles=64, scenario="scenario2")
    if reset_first:  # a mid-episode env is cloudpickled into the copies
        env.reset(seed=0)
        env.step({a: np.zeros(3, dtype=np.float32) for a in env.agents})
    venv = ss.pettingzoo_env_to_vec_env_v1(env)
    return ss.concat_vec_envs_v1(venv, COPIES, num_cpus=0, base_class="stable_baselines3")


def train(seed: int):
    """The README's workaround: seed SB3 with set_random_seed and the copies through the
    concatenated env's reset(seed=...) (copy i gets seed + i; auto-resets continue each copy's
    stream), then PPO without ``seed=``."""
    set_random_seed(seed)
    venv = supersuit_vec_env()
    venv.venv.reset(seed=seed)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=128, n_epochs=2, device="cpu", verbose=0)
    before = torch.nn.utils.parameters_to_vector(model.policy.parameters()).detach().clone()
    model.learn(total_timesteps=64 * COPIES * N_ROBOTS)  # one rollout, two epochs of updates
    after = torch.nn.utils.parameters_to_vector(model.policy.parameters()).detach().clone()
    return model, before, after


@pytest.mark.parametrize("reset_first", [False, True], ids=["fresh", "mid-episode"])
def test_supersuit_builds_independent_copies_of_the_env(reset_first):
    venv = supersuit_vec_env(reset_first)
    assert venv.num_envs == COPIES * N_ROBOTS
    obs = venv.venv.reset(seed=3)[0]
    assert obs.shape == (COPIES * N_ROBOTS, observation_size(N_ROBOTS))
    assert not np.array_equal(obs[:N_ROBOTS], obs[N_ROBOTS:])  # copy 0 (seed 3) != copy 1 (seed 4)
    direct, _ = stav0.parallel_env(n_robots=N_ROBOTS, max_cycles=64, scenario="scenario2").reset(seed=4)
    np.testing.assert_array_equal(obs[N_ROBOTS:], np.stack(list(direct.values())))
    acts = np.zeros((COPIES * N_ROBOTS, 3), dtype=np.float32)
    for _ in range(64):
        obs, rewards, dones, infos = venv.step(acts)
    assert dones.all() and np.isfinite(rewards).all()  # every copy truncated at max_cycles, reset
    assert all(info["terminal_observation"].shape == obs.shape[1:] for info in infos)


@pytest.fixture
def one_torch_thread():
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(old)


@pytest.mark.slow
@pytest.mark.usefixtures("one_torch_thread")
def test_sb3_ppo_learns_through_supersuit_and_the_seeding_workaround_reproduces_it():
    model, before, after = train(0)
    assert model.num_timesteps == 64 * COPIES * N_ROBOTS
    logged = model.logger.name_to_value
    assert logged["train/approx_kl"] > 0 and np.isfinite(logged["train/value_loss"])
    assert not torch.equal(before, after)  # PPO updated the policy
    _, _, again = train(0)
    _, _, other = train(1)
    assert torch.equal(after, again)  # same seed: the same weights, bit for bit
    assert not torch.equal(after, other)
