"""MAPPO / IPPO (agents/learned/marl): they learn, are reproducible, act the same in the
training env and in the common loop, and the actor's input is local only."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch

pytest.importorskip("torchrl")

from agents.base import LoopView
from agents.learned.marl.envs import FeatureTransform, make_train_env
from agents.learned.marl.features import FeatureSettings, LocalFeatures
from agents.learned.marl.loop_env import SwarmLoopEnv, raw_observation
from agents.learned.marl.networks import (
    FEATURES_KEY,
    OBS_KEY,
    STATE_KEY,
    NetSettings,
    make_actor,
    make_critic,
)
from agents.learned.marl.policy import TorchRLPolicy, actor_from_checkpoint, load_torchrl_policy
from agents.learned.marl.train import PPOSettings, train_marl
from agents.loop import run_episodes
from agents.registry import make_policy
from swarm_ta_env import WorldConfig
from swarm_ta_env.envs.contract import normalized_to_raw

pytestmark = pytest.mark.usefixtures("one_numba_thread")
TINY = PPOSettings(n_envs=2, rollout_steps=10, iterations=2, epochs=2, minibatch_frames=10)
SYNC10 = WorldConfig(control="sync", control_period_s=0.1, duration_s=10.0)


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A MAPPO model with messages and a 2-d code, trained for two tiny iterations."""
    out = tmp_path_factory.mktemp("marl") / "tiny.pt"
    torch.set_num_threads(1)
    train_marl("mappo", "scenario2", 0.5, out=out, ppo=TINY, seed=3,
               features=FeatureSettings(messages=True, code_dim=2), world=SYNC10)
    return out


def _mean_reward_random(seed: int, steps: int) -> float:
    env = SwarmLoopEnv(8, "scenario1", 0.0, SYNC10, seed=seed)
    torch.manual_seed(seed)
    td = env.rollout(steps)  # uniform random actions from the action spec
    return float(td.get(("next", "robots", "reward")).mean())


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["mappo", "ippo"])
def test_training_improves_reward_beyond_random(algo: str) -> None:
    # scenario 1 at w = 0: Pi = f(x) = G(x; 0.6, 0.2), best genome 0.6 (Pi = 1). Uniform random
    # genomes give E[Pi] ~ 0.33; the untrained actor keeps its random initial genomes (~0.3).
    ppo = PPOSettings(n_envs=8, rollout_steps=50, iterations=5, epochs=4, minibatch_frames=100)
    res = train_marl(algo, "scenario1", 0.0, ppo=ppo, seed=0, world=SYNC10)
    rewards = res.curve["reward"]
    random_reward = _mean_reward_random(0, 100)
    # margin 0.15 ~ 5x the spread of a 8-env random rollout's mean reward (std of Pi ~ 0.3 over
    # 16k robot transitions, strongly correlated within an episode); measured run: 0.25 -> 0.74
    assert rewards[-1] > random_reward + 0.15
    assert rewards[-1] > rewards[0] + 0.15
    # and the trained model, evaluated in async mode through the common loop, beats random too
    policy = TorchRLPolicy(actor_from_checkpoint(res.checkpoint), res.checkpoint["rho_scale"])
    world = WorldConfig(duration_s=10.0)
    learned = run_episodes(policy, "scenario1", 0.0, 5, world, optimality_gap=False)
    rand = run_episodes("random", "scenario1", 0.0, 5, world, optimality_gap=False)
    assert learned.metrics["mean_total"].mean() > rand.metrics["mean_total"].mean() + 3.0


def test_same_seed_same_weights() -> None:
    feats = FeatureSettings(messages=True, code_dim=1)
    runs = [train_marl("mappo", "scenario1", 0.5, ppo=TINY, seed=s, features=feats, world=SYNC10)
            for s in (5, 5, 6)]
    a, b, c = (r.checkpoint for r in runs)
    for part in ("actor_net", "critic"):
        assert a[part].keys() == b[part].keys()
        for k in a[part]:
            assert torch.equal(a[part][k], b[part][k]), (part, k)
    assert any(not torch.equal(a["actor_net"][k], c["actor_net"][k]) for k in a["actor_net"])
    assert a["curve"]["reward"] == b["curve"]["reward"]


@pytest.mark.parametrize("backend", ["native", "loop"])
def test_common_loop_and_env_give_the_same_actions(tiny_model: Path, backend: str) -> None:
    """Step the training env with the TorchRL actor (mean action); at every loop rebuild the
    observation from the engine's LoopView (what the common loop sees) and compare."""
    from tensordict.nn import TensorDictSequential
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from agents.learned.marl.networks import make_action_writer
    from agents.learned.marl.policy import read_checkpoint

    ckpt = read_checkpoint(tiny_model)
    feats = FeatureSettings(**ckpt["features"])
    net = NetSettings(**{**ckpt["net"], "hidden": tuple(ckpt["net"]["hidden"])})
    actor = make_actor(feats, net)
    actor.module[0].module.load_state_dict(ckpt["actor_net"])
    module = TensorDictSequential(actor, make_action_writer())
    env = make_train_env(3, "scenario2", 0.5, world=SYNC10, seed=11, features=feats, backend=backend)
    policy = load_torchrl_policy(tiny_model)
    policy.reset(3, 20, [0, 1, 2])
    td = env.reset()
    policy.codes = td.get(("robots", "code")).numpy().copy()  # the env drew the codes
    base = env.base_env
    engine = base.inner.engine if backend == "loop" else base.engine
    compared = 0
    for _ in range(6):
        with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
            td = module(td)
        view = LoopView.from_engine(engine)
        obs = raw_observation(view.fires, view.genomes, view.pi, view.msg_y, view.msg_rho,
                              view.inbox_count, view.inbox_messages, 19)
        np.testing.assert_array_equal(obs, td.get(OBS_KEY).numpy())
        x, y, rho = policy.act(view)
        ex, ey, erho = normalized_to_raw(td.get(("robots", "action")).numpy(), policy.rho_scale)
        np.testing.assert_allclose(x, ex, rtol=0, atol=1e-6)  # float32 actions in both paths
        np.testing.assert_array_equal(y, ey)
        np.testing.assert_allclose(rho, erho, rtol=0, atol=1e-6)
        compared += int(view.fires.sum())
        td = env.step(td).get("next")
    assert compared == 6 * 3 * 20


def test_actor_input_is_local_only() -> None:
    feats = FeatureSettings(messages=True, code_dim=1)
    net = NetSettings(state_dim=180)
    actor = make_actor(feats, net)
    assert set(actor.in_keys) == {FEATURES_KEY}
    # ... and the features are made from the observation and the code alone
    env = make_train_env(2, "scenario1", 0.5, world=SYNC10, features=feats, backend="loop")
    feature_t = env.transform[-1]
    assert isinstance(feature_t, FeatureTransform)
    td = env.reset()
    recomputed = LocalFeatures(feats)(td.get(OBS_KEY), td.get(("robots", "code")))
    torch.testing.assert_close(td.get(FEATURES_KEY), recomputed, rtol=0, atol=0)
    assert STATE_KEY in make_critic("mappo", feats, net).in_keys
    assert STATE_KEY not in make_critic("ippo", feats, NetSettings()).in_keys
    # a robot's features depend on its own fields and its valid inbox slots only, in any order
    rng = np.random.default_rng(0)
    obs = rng.uniform(0, 1, (6 + 5 * 19,)).astype(np.float32)
    obs[5] = 4
    slots = obs[6:].reshape(19, 5)
    slots[:, 4] = 0.0
    slots[:4, 4] = 1.0
    f = LocalFeatures(FeatureSettings(messages=True))
    base = f(torch.from_numpy(obs))
    shuffled = obs.copy()
    s2 = shuffled[6:].reshape(19, 5)
    s2[:4] = slots[[2, 0, 3, 1]]
    s2[4:, :4] = rng.uniform(-5, 5, (15, 4))  # garbage in the invalid slots
    torch.testing.assert_close(f(torch.from_numpy(shuffled)), base, rtol=0, atol=1e-6)
    # the swarm: changing robots that robot 0 has not heard (genome, Pi) leaves its action alone
    pol = TorchRLPolicy(actor.module[0].module, 1.0)
    view = _view(rng)
    pol.reset(1, 5, [0])
    x0, y0, r0 = pol.act(view)
    heard = set(view.inbox_messages[0, 0, : view.inbox_count[0, 0], 0])
    other = _view(rng, view)
    assert not heard & set(other.genomes[0, 3:])
    pol.reset(1, 5, [0])
    x1, y1, r1 = pol.act(other)
    assert (x1[0, 0], y1[0, 0], r1[0, 0]) == (x0[0, 0], y0[0, 0], r0[0, 0])
    assert x1[0, 3] != x0[0, 3]


def _view(rng: np.random.Generator, like: LoopView | None = None) -> LoopView:
    """5 robots; robot 0 heard robots 1 and 2; ``like``: the same but robots 3, 4 redrawn."""
    g = rng.uniform(0, 1, (1, 5)) if like is None else like.genomes.copy()
    pi = rng.uniform(0, 1, (1, 5)) if like is None else like.pi.copy()
    if like is not None:
        g[0, 3:], pi[0, 3:] = rng.uniform(0, 1, 2), rng.uniform(0, 1, 2)
    count = np.array([[2, 1, 1, 0, 0]], dtype=np.int32)
    msgs = np.zeros((1, 5, 4, 4))
    msgs[0, 0, 0] = g[0, 1], pi[0, 1], 1, 0
    msgs[0, 0, 1] = g[0, 2], pi[0, 2], -1, 0.3
    msgs[0, 1, 0] = g[0, 0], pi[0, 0], 1, 0
    msgs[0, 2, 0] = g[0, 0], pi[0, 0], 1, 0
    return LoopView(np.ones((1, 5), bool), g, pi, np.ones((1, 5)), np.zeros((1, 5)), count, msgs)


def test_torchrl_prefix_runs_in_the_common_loop(tiny_model: Path) -> None:
    world = WorldConfig(duration_s=3.0)
    a = run_episodes(f"torchrl:{tiny_model}", "scenario2", 0.5, [4, 5], world, optimality_gap=False,
                     policy_kwargs={"deterministic": False})
    b = run_episodes(f"torchrl:{tiny_model}", "scenario2", 0.5, [5], world, optimality_gap=False,
                     policy_kwargs={"deterministic": False})
    again = run_episodes(f"torchrl:{tiny_model}", "scenario2", 0.5, [4, 5], world, optimality_gap=False,
                         policy_kwargs={"deterministic": False})
    np.testing.assert_array_equal(a.metrics["mean_total"], again.metrics["mean_total"])
    # float32 matrix products may round differently for another batch size (measured: 2e-9
    # relative); a batch-dependent noise stream would differ by ~1e-2 (the noise's effect)
    np.testing.assert_allclose(a.metrics["mean_total"][1], b.metrics["mean_total"][0], rtol=1e-6)
    assert a.config["algorithm"] == "torchrl:tiny.pt"
    mean = run_episodes(f"torchrl:{tiny_model}", "scenario2", 0.5, [5], world, optimality_gap=False)
    assert mean.metrics["mean_total"][0] != b.metrics["mean_total"][0]  # sampling is not the mean


def test_bad_model_files(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="does not exist"):
        make_policy(f"torchrl:{tmp_path / 'none.pt'}")
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a model")
    with pytest.raises(ValueError, match="not a torchrl swarm model"):
        load_torchrl_policy(junk)
    torch.save({"format": "other"}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="not a torchrl swarm model"):
        load_torchrl_policy(tmp_path / "other.pt")
    with pytest.raises(ValueError, match="algo"):
        train_marl("qmix", ppo=TINY)


def test_train_marl_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from swarm_ta_cli.cli import main

    out = tmp_path / "cli.pt"
    assert main(["train-marl", "--algo", "ippo", "--iterations", "1", "--n-envs", "2", "--rollout-steps", "5",
                 "--duration", "1", "--genome-only", "--out", str(out), "--json", "--no-progress"]) == 0
    assert '"algo": "ippo"' in capsys.readouterr().out
    assert load_torchrl_policy(out).actor.n_actions == 1  # genome only
    assert main(["train-marl", "--w", "2", "--out", str(out)]) == 2
    assert "--w must be a number in [0, 1]" in capsys.readouterr().err


def test_loop_env_state_holds_every_robots_current_heading() -> None:
    # the loop env's critic state is the native env's (encoding.encode_state): cos / sin of the
    # heading NOW for every robot, turning ones included (it once read the engine's cached
    # cos / sin, which a turn leaves stale until it ends)
    from swarm_ta_env.sim import layout as L

    world = SYNC10.replace(forward_mean_s=1.0)  # short runs: many robots turn at any loop
    env = SwarmLoopEnv(3, "scenario1", 0.5, world, seed=2)
    torch.manual_seed(2)
    td = env.rollout(12)
    state = td["next", "state"][:, -1].numpy()  # [envs, steps, 9 N]: after the last step
    R = env.inner.engine.state.robots
    turning = R[:, L.MOTION] == L.TURN
    assert turning.any()
    cos = np.vectorize(math.cos)(R[:, L.HEADING]).astype(np.float32)
    sin = np.vectorize(math.sin)(R[:, L.HEADING]).astype(np.float32)
    np.testing.assert_array_equal(state[:, 7::9], cos)
    np.testing.assert_array_equal(state[:, 8::9], sin)
