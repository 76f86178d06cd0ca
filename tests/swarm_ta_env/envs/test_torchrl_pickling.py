"""The native TorchRL env (swarm_ta_env/torchrl.py) pickles (pickle and cloudpickle) before
reset, mid-episode and after the end, and its copy continues the same episode bit for bit; its
guard on non-finite actions names the env, the robot and the value."""

from __future__ import annotations

import pickle

import cloudpickle
import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from torchrl.envs.utils import check_env_specs  # noqa: E402

from swarm_ta_env.torchrl import make_env  # noqa: E402

pytestmark = pytest.mark.usefixtures("one_numba_thread")
PICKLERS = [pytest.param(pickle, id="pickle"), pytest.param(cloudpickle, id="cloudpickle")]
STEPS = 50
KEY = ("robots", "action")


def round_trip(obj, pickler):
    return pickler.loads(pickler.dumps(obj))


def assert_same_td(a, b) -> None:
    keys = sorted(a.keys(True, True), key=str)
    assert keys == sorted(b.keys(True, True), key=str)
    for k in keys:
        assert torch.equal(a.get(k), b.get(k)), k


def steps(envs, tds, n: int, rng: np.random.Generator):
    """``n`` steps of both envs with the same random actions in [-1, 1] (auto-resets included),
    every output compared; returns the next input tensordicts."""
    a, b = envs
    ta, tb = tds
    for _ in range(n):
        act = torch.from_numpy(rng.uniform(-1.0, 1.0, (a.num_envs, a.n_agents, 3)).astype(np.float32))
        ta.set(KEY, act.clone())
        tb.set(KEY, act.clone())
        out_a, out_b = a.step_and_maybe_reset(ta), b.step_and_maybe_reset(tb)
        assert_same_td(out_a[0], out_b[0])  # this step, "next" included
        ta, tb = out_a[1], out_b[1]
        assert_same_td(ta, tb)
    return ta, tb


@pytest.mark.parametrize("pickler", PICKLERS)
def test_native_env_round_trips_before_reset_mid_episode_and_after_the_end(pickler):
    rng = np.random.default_rng(0)
    env = make_env(3, n_robots=6, max_cycles=60, scenario="scenario2_noisy", seed=5)
    copy = round_trip(env, pickler)  # before reset: the pending seeds travel along
    tds = steps((env, copy), (env.reset(), copy.reset()), 30, rng)
    copy = round_trip(env, pickler)  # mid-episode
    tds = (tds[0], tds[0].clone())
    tds = steps((env, copy), tds, 29, rng)  # up to the step before the end
    ta = tds[0].set(KEY, torch.zeros(3, 6, 3))
    last = env.step(ta)
    assert bool(last["next", "done"].all()) and env.engine.done
    copy = round_trip(env, pickler)  # after the end
    with pytest.raises(RuntimeError, match="call reset"):
        copy.step(last.exclude("next"))
    steps((env, copy), (env.reset(), copy.reset()), STEPS, rng)  # both continue the seed streams
    assert env.last_seeds == copy.last_seeds


def test_unpickled_native_env_still_passes_check_env_specs():
    env = make_env(2, n_robots=4, duration_s=0.2, seed=0)
    env.rollout(5)
    check_env_specs(round_trip(env, cloudpickle))


# ---------------------------------------------------------------- the non-finite action guard
@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf")], ids=["nan", "+inf", "-inf"])
@pytest.mark.parametrize("b, n, j", [(0, 0, 0), (2, 4, 2), (1, 3, 1)])
def test_non_finite_action_raises_naming_env_robot_and_value(value, b, n, j):
    env = make_env(3, n_robots=5, duration_s=0.5, seed=0)
    ref = make_env(3, n_robots=5, duration_s=0.5, seed=0)
    td, td_ref = env.reset(), ref.reset()
    bad = torch.zeros(3, 5, 3)
    bad[b, n, j] = value
    shown = [0.0, 0.0, 0.0]
    shown[j] = value
    with pytest.raises(ValueError) as err:
        env.step(td.set(KEY, bad))
    assert str(err.value) == f"action of robot_{n} in env {b} must be finite, got {shown}"
    # the rejected step changed nothing: the env goes on exactly like one that never saw it
    good = torch.full((3, 5, 3), 0.25)
    assert_same_td(env.step(td.set(KEY, good.clone())), ref.step(td_ref.set(KEY, good.clone())))


def test_first_bad_robot_is_named_when_several_are_non_finite():
    env = make_env(2, n_robots=4, duration_s=0.2, seed=0)
    td = env.reset()
    bad = torch.zeros(2, 4, 3)
    bad[1, 0, 0], bad[0, 2, 1], bad[0, 3, 2] = float("inf"), float("nan"), -float("inf")
    first = r"^action of robot_2 in env 0 must be finite, got \[0.0, nan, 0.0\]$"
    with pytest.raises(ValueError, match=first):
        env.step(td.set(KEY, bad))


@pytest.mark.parametrize("kwargs", [{}, {"action_mode": "raw", "dtype": np.float64}])
def test_finite_actions_at_the_bounds_pass(kwargs):
    env = make_env(2, n_robots=4, duration_s=0.2, seed=0, **kwargs)
    spec = env.full_action_spec[KEY]
    td = env.reset()
    for bound in (spec.space.low, spec.space.high):
        out = env.step(td.set(KEY, bound.clone()))["next"]
        assert torch.isfinite(out["robots", "observation"]).all()
        assert env.observation_spec.is_in(out.select(*env.observation_spec.keys(True, True)))
        td = out
    assert float(spec.space.high[..., 2].max()) == (1e6 if kwargs else 1.0)  # raw rho reaches rho_limit
