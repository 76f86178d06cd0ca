"""Tests of the native TorchRL env (swarm_ta_env/torchrl.py) and of TorchRL's PettingZooWrapper
on swarm_task_allocation_v0."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from tensordict import TensorDict  # noqa: E402

try:  # the tutorial's SyncDataCollector: TorchRL 0.11 renamed it Collector, 0.15 has no old name
    from torchrl.collectors import Collector as SyncDataCollector
except ImportError:  # TorchRL < 0.11
    from torchrl.collectors import SyncDataCollector
from torchrl.envs import FrameSkipTransform, TransformedEnv  # noqa: E402
from torchrl.envs.libs.pettingzoo import PettingZooWrapper  # noqa: E402
from torchrl.envs.utils import check_env_specs  # noqa: E402

from swarm_ta_env import swarm_task_allocation_v0 as stav0  # noqa: E402
from swarm_ta_env.torchrl import make_env  # noqa: E402

pytestmark = pytest.mark.usefixtures("one_numba_thread")
SMALL = {"n_robots": 5, "duration_s": 0.2}
RAW64 = {"dtype": np.float64, "action_mode": "raw"}


# ---------------------------------------------------------------- specs
@pytest.mark.parametrize("kwargs", [{}, RAW64, {"control": "sync", "ticks_per_step": 10,
                                                "scenario": "scenario2_noisy", "obs_slots": 2}])
def test_check_env_specs_passes_on_the_native_env(kwargs):
    env = make_env(3, **{**SMALL, **kwargs}, seed=0)
    check_env_specs(env)
    td = env.rollout(25, break_when_any_done=False)  # crosses auto-resets
    keys = list(env.observation_spec.keys(True, True))
    for t in range(25):  # observations and states always inside their (finite) space
        assert env.observation_spec.is_in(td[:, t].select(*keys))
        assert env.observation_spec.is_in(td["next"][:, t].select(*keys))


def test_layout_imitates_vmas():
    env = make_env(4, n_robots=6, duration_s=0.1)
    N, D = 6, 6 + 5 * 5
    assert env.batch_size == torch.Size([4]) and env.group_map == {"robots": [f"robot_{i}" for i in range(6)]}
    assert env.n_agents == 6 and env.agent_names == env.group_map["robots"]
    assert env.action_key == ("robots", "action") and env.reward_key == ("robots", "reward")
    assert env.full_observation_spec["robots", "observation"].shape == (4, N, D)
    assert env.full_observation_spec["state"].shape == (4, 9 * N)
    assert env.full_action_spec["robots", "action"].shape == (4, N, 3)
    assert env.full_reward_spec["robots", "reward"].shape == (4, N, 1)
    assert set(env.full_done_spec.keys()) == {"done", "terminated", "truncated"}
    assert all(env.full_done_spec[k].shape == (4, 1) for k in ("done", "terminated", "truncated"))
    assert env.full_observation_spec["robots", "observation"].dtype == torch.float32
    assert env.full_action_spec["robots", "action"].space.low.min() == -1.0
    assert make_env(2, group="agents", **SMALL).action_key == ("agents", "action")


def test_pettingzoo_wrapper_with_state_passes_check_env_specs():
    env = PettingZooWrapper(env=stav0.parallel_env(**SMALL), return_state=True,
                            categorical_actions=False, seed=0)
    check_env_specs(env)
    td = env.rollout(5)
    assert td["state"].shape == (5, 9 * 5) and td["state"].dtype == torch.float32



def test_pettingzoo_wrapper_set_seed_then_rollout_across_auto_resets_is_reproducible():
    def run():
        env = PettingZooWrapper(env=stav0.parallel_env(n_robots=4, duration_s=0.05),
                                return_state=True, categorical_actions=False)
        env.set_seed(3)
        torch.manual_seed(0)
        return env.rollout(12, break_when_any_done=False)  # 5-step episodes: two auto-resets
    a, b = run(), run()
    assert a["next", "done"][:, 0].tolist() == [t in (4, 9) for t in range(12)]
    for key in (("robot", "observation"), "state", ("next", "robot", "reward")):
        assert torch.equal(a[key], b[key]), key
    starts = {a["robot", "observation"][t].numpy().tobytes() for t in (0, 5, 10)}
    assert len(starts) == 3  # the unseeded auto-resets continued the stream: new episodes

# ---------------------------------------------------------------- equality with PettingZoo
def pz_frame(envs, results):
    agents = envs[0].possible_agents
    obs = np.stack([np.stack([r[0][a] for a in agents]) for r in results])
    return obs, np.stack([e.state() for e in envs])


@pytest.mark.parametrize("kwargs", [{"scenario": "scenario2_noisy"},
                                    {"scenario": "scenario1", "message_model": "snapshot",
                                     "control": "sync", "comm_range_m": 1.0}])
def test_native_env_equals_pettingzoo_env_on_same_seeds_and_actions(kwargs):
    B, N = 3, 6
    kw = {"n_robots": N, "duration_s": 0.15, **RAW64, **kwargs}
    native = make_env(B, seed=40, **kw)
    zoo = [stav0.parallel_env(**kw) for _ in range(B)]
    rng = np.random.default_rng(1)
    for ep in range(3):  # the first episode seeded, then two auto-reset ones from the streams
        td = native.reset()
        obs, state = pz_frame(zoo, [z.reset(seed=40 + b if ep == 0 else None) for b, z in enumerate(zoo)])
        assert native.last_seeds == [z.last_seed for z in zoo]
        assert np.array_equal(td["robots", "observation"].numpy(), obs)
        assert np.array_equal(td["state"].numpy(), state)
        while True:
            A = rng.uniform([0.0, -1.0, -3.0], [1.0, 1.0, 3.0], size=(B, N, 3))
            td["robots", "action"] = torch.from_numpy(A)
            nxt = native.step(td)["next"]
            res = [z.step(dict(zip(z.possible_agents, A[b], strict=True))) for b, z in enumerate(zoo)]
            obs, state = pz_frame(zoo, res)
            rew = np.stack([[r[1][a] for a in zoo[0].possible_agents] for r in res])
            assert np.array_equal(nxt["robots", "observation"].numpy(), obs)
            assert np.array_equal(nxt["robots", "reward"].numpy()[..., 0], rew)
            assert np.array_equal(nxt["state"].numpy(), state)
            done = bool(nxt["done"].all())
            assert done == (not zoo[0].agents) and bool(nxt["done"].any()) == done
            assert np.array_equal(nxt["truncated"].numpy(), nxt["done"].numpy())
            assert not nxt["terminated"].any()
            if done:
                break
            td = nxt


def test_normalized_native_actions_map_like_the_pettingzoo_env():
    kw = {"n_robots": 4, "duration_s": 0.1, "control": "sync", "rho_scale": 3.0}
    native = make_env(1, seed=2, dtype=np.float64, **kw)
    zoo = stav0.parallel_env(dtype=np.float64, **kw)
    td = native.reset()
    zoo.reset(seed=2)
    A = np.array([[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0], [0.0, 0.0, 0.0], [0.5, -0.25, -0.5]])
    td["robots", "action"] = torch.from_numpy(A[None])
    nxt = native.step(td)["next"]
    obs, *_ = zoo.step(dict(zip(zoo.possible_agents, A, strict=True)))
    got = nxt["robots", "observation"].numpy()[0][:, [0, 2, 3]]
    assert got.tolist() == [[0.0, -1.0, -3.0], [1.0, 1.0, 3.0], [0.5, 1.0, 0.0], [0.75, -1.0, -1.5]]
    assert np.array_equal(got, np.stack([obs[a][[0, 2, 3]] for a in zoo.possible_agents]))


def test_out_of_space_native_actions_are_clipped():
    kw = {"n_robots": 3, "duration_s": 0.1, "control": "sync"}
    native = make_env(1, seed=0, **kw)
    td = native.reset()
    td["robots", "action"] = torch.tensor([[[3.0, 0.2, -9.0], [-3.0, -0.2, 9.0], [0.0, 0.0, 0.0]]])
    obs = native.step(td)["next", "robots", "observation"][0]
    assert obs[:, [0, 2, 3]].tolist() == [[1.0, 1.0, -5.0], [0.0, -1.0, 5.0], [0.5, 1.0, 0.0]]


@pytest.mark.parametrize("kwargs", [{}, RAW64, {"action_mode": "raw"},
                                    {"dtype": np.float64, "rho_scale": 3.7}])
def test_native_action_conversion_is_clip_then_to_raw_bit_for_bit(kwargs):
    env = make_env(4, n_robots=5, duration_s=0.1, **kwargs)
    lo, hi = env.contract.space_low, env.contract.space_high
    rng = np.random.default_rng(0)
    for adt in (np.float32, np.float64):
        A = (rng.standard_normal((4, 5, 3)) * 3).astype(adt)
        u = rng.random(A.shape)  # signed zeros and actions exactly on the bounds too
        A[u < 0.15], A[(u >= 0.15) & (u < 0.3)] = -0.0, 0.0
        at_lo, at_hi = (u >= 0.3) & (u < 0.4), (u >= 0.4) & (u < 0.5)
        A[at_lo], A[at_hi] = np.broadcast_to(lo, A.shape)[at_lo], np.broadcast_to(hi, A.shape)[at_hi]
        for actions in (A, np.asfortranarray(A)):
            ref = np.moveaxis(env.contract.to_raw(np.clip(actions, lo, hi)), -1, 0)
            got = env._raw_actions(actions)
            assert got.dtype == np.float64 and got.flags.c_contiguous
            assert np.array_equal(got.view(np.uint64), ref.view(np.uint64))


def test_raw_native_action_minus_zero_at_the_zero_bound_becomes_plus_zero():
    # np.clip against the [3] bounds returns the bound's +0.0 for x = -0.0 (rho keeps -0.0)
    native = make_env(1, seed=0, n_robots=3, duration_s=0.1, control="sync", **RAW64)
    td = native.reset()
    td["robots", "action"] = torch.tensor([[[-0.0, -0.0, -0.0], [0.0, 0.5, 0.0], [-0.0, 0.0, -0.0]]],
                                          dtype=torch.float64)
    obs = native.step(td)["next", "robots", "observation"][0].numpy()
    assert np.signbit(obs[:, [0, 3]]).tolist() == [[False, True], [False, False], [False, True]]

# ---------------------------------------------------------------- seeding across auto-resets
def rollout_bytes(seed, steps=45, **kw):
    env = make_env(2, seed=seed, **{**SMALL, "scenario": "scenario1_noisy", **kw})
    torch.manual_seed(7)  # the random actions of rollout() come from torch's generator
    td = env.rollout(steps, break_when_any_done=False)
    return td, env


def test_set_seed_then_rollout_across_auto_resets_is_reproducible():
    a, _ = rollout_bytes(3)
    b, _ = rollout_bytes(3)
    assert torch.equal(a["robots", "observation"], b["robots", "observation"])
    assert torch.equal(a["next", "robots", "reward"], b["next", "robots", "reward"])
    done = a["next", "done"][0, :, 0]
    assert int(done.sum()) == 2  # 20-tick episodes, 45 steps: two auto-resets
    starts = [0, *(torch.nonzero(done)[:, 0] + 1).tolist()]
    first_obs = [a["robots", "observation"][0, t].numpy().tobytes() for t in starts]
    assert len(set(first_obs)) == 3  # consecutive episodes differ
    c, _ = rollout_bytes(4)
    assert not torch.equal(a["robots", "observation"][:, 0], c["robots", "observation"][:, 0])


def test_same_seeds_through_sync_data_collector():
    def collect():
        env = make_env(2, seed=11, **{**SMALL, "scenario": "scenario2_noisy"})
        torch.manual_seed(0)
        col = SyncDataCollector(env, None, frames_per_batch=2 * 30, total_frames=2 * 90)
        out = torch.cat([b["robots", "observation"].clone() for b in col], dim=1)
        col.shutdown()
        return out
    a, b = collect(), collect()
    assert a.shape[:2] == (2, 90) and torch.equal(a, b)
    # episode starts at steps 0, 20, 40, ...: the collector auto-reset continued the streams
    assert len({a[0, t].numpy().tobytes() for t in (0, 20, 40, 60, 80)}) == 5


# ---------------------------------------------------------------- resets, ticks_per_step
def test_reset_masks():
    env = make_env(3, seed=5, **SMALL)
    first = env.reset()["robots", "observation"]
    env.set_seed(5)
    again = env.reset(TensorDict({"_reset": torch.ones(3, 1, dtype=torch.bool)}, batch_size=[3]))
    assert torch.equal(first, again["robots", "observation"])
    # an all-False mask resets nothing (EnvBase._reset is the hook TorchRL calls with the mask;
    # EnvBase.reset then fills the not-reset entries from its input tensordict)
    none = env._reset(TensorDict({"_reset": torch.zeros(3, 1, dtype=torch.bool)}, batch_size=[3]))
    assert torch.equal(none["robots", "observation"], again["robots", "observation"])
    fresh = make_env(3, **SMALL)
    with pytest.raises(RuntimeError, match="call reset"):
        fresh.step(fresh.full_action_spec.rand())


def test_partial_reset_restarts_one_env_on_its_own_clock():
    # env 1 is reset after 7 of 20 ticks: envs 0 and 2 carry on undisturbed, env 1 runs exactly
    # the lone episode of its new seed (the PettingZoo env with that seed, same actions), and
    # its episode ends 7 steps after the others'
    kw = {"n_robots": 5, "duration_s": 0.2, **RAW64}
    env, ref = make_env(3, seed=5, **kw), make_env(3, seed=5, **kw)
    td, td_ref = env.reset(), ref.reset()
    rng = np.random.default_rng(0)

    def act(n_envs: int) -> torch.Tensor:
        a = np.stack([rng.uniform(0, 1, (n_envs, 5)), rng.uniform(-1, 1, (n_envs, 5)),
                      rng.normal(0, 1, (n_envs, 5))], -1)
        return torch.from_numpy(a)

    for _ in range(7):
        a = act(3)
        td = env.step(td.set(("robots", "action"), a))["next"]
        td_ref = ref.step(td_ref.set(("robots", "action"), a.clone()))["next"]
    # _reset is TorchRL's hook (EnvBase.reset would fill envs 0 and 2 from its input)
    out = env._reset(TensorDict({"_reset": torch.tensor([[False], [True], [False]])}, batch_size=[3]))
    obs = out["robots", "observation"]
    assert torch.equal(obs[[0, 2]], td_ref["robots", "observation"][[0, 2]])
    lone = stav0.parallel_env(**kw)
    o, _ = lone.reset(seed=env.last_seeds[1])
    agents = lone.possible_agents
    assert torch.equal(obs[1], torch.from_numpy(np.stack([o[x] for x in agents])))
    td = out
    for k in range(20):
        a = act(3)
        if k < 13:
            td_ref = ref.step(td_ref.set(("robots", "action"), a.clone()))["next"]
        td = env.step(td.set(("robots", "action"), a))["next"]
        o, r, *_ = lone.step({x: a[1, i].numpy() for i, x in enumerate(agents)})
        assert torch.equal(td["robots", "observation"][1], torch.from_numpy(np.stack([o[x] for x in agents])))
        assert np.array_equal(td["robots", "reward"][1, :, 0].numpy(), np.array([r[x] for x in agents]))
        if k < 13:
            assert torch.equal(td["robots", "observation"][[0, 2]], td_ref["robots", "observation"][[0, 2]])
        assert td["done"][:, 0].tolist() == [k >= 12, k == 19, k >= 12]


def test_ticks_per_step_equals_frame_skip_and_gives_one_decision_per_sync_loop():
    kw = {"n_robots": 5, "duration_s": 0.5, "control": "sync", "scenario": "scenario1_noisy", **RAW64}
    fast = make_env(2, seed=9, ticks_per_step=10, **kw)
    skip = TransformedEnv(make_env(2, seed=9, **kw), FrameSkipTransform(10))
    torch.manual_seed(1)
    a = fast.rollout(5, break_when_any_done=False)
    torch.manual_seed(1)
    b = skip.rollout(5, break_when_any_done=False)
    for key in (("next", "robots", "observation"), ("next", "robots", "reward"), ("next", "state"),
                ("next", "done")):
        assert torch.equal(a[key], b[key]), key
    assert a["robots", "observation"][..., 4].eq(1.0).all()  # every robot acts at every step
    assert a["next", "done"][:, -1].all() and not a["next", "done"][:, :-1].any()  # 50 ticks = 5 steps


@pytest.mark.parametrize(("kwargs", "pattern"), [
    ({"num_envs": 0}, r"num_envs must be an integer in \[1, inf\), got 0"),
    ({"ticks_per_step": 0}, r"ticks_per_step must be an integer in \[1, inf\), got 0"),
    ({"arena_size": 2.0}, "unknown world field 'arena_size'"),
    ({"group": ""}, "group must be a non-empty string"),
    ({"action_mode": "x"}, "action_mode must be one of 'normalized', 'raw', got 'x'"),
])
def test_bad_native_arguments_raise(kwargs, pattern):
    args = {"num_envs": 2, **SMALL, **kwargs}
    with pytest.raises(ValueError, match=pattern):
        make_env(**args)
