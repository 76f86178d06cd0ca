"""Neuroevolution (agents/learned/neuroevo): CMA-ES improves team fitness, is reproducible bit
for bit, evaluates a candidate the same alone or inside a population batch, and a saved model
loads through make_policy and acts identically."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("torchrl")
pytest.importorskip("cma")

from agents.base import LoopView
from agents.learned.neuroevo.model_file import FORMAT, read_model
from agents.learned.neuroevo.network import GENOME_CLIP, NetworkSettings, genome_update, unpack
from agents.learned.neuroevo.policy import NeuroevoPolicy, load_cmaes_policy
from agents.learned.neuroevo.train import (
    evaluate_population,
    expected_loops_per_robot,
    initial_mean,
    train_cmaes,
)
from agents.loop import run_episodes
from agents.registry import make_policy
from swarm_ta_env import WorldConfig

pytestmark = pytest.mark.usefixtures("one_numba_thread")
SHORT = WorldConfig(duration_s=2.0)  # 200 ticks, ~20 loops per robot: the cheap tests
TEN_S = WorldConfig(duration_s=10.0)


def _generation(world: WorldConfig, popsize: int, episodes: int = 2) -> float:
    return popsize * episodes * world.n_robots * expected_loops_per_robot(world)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory):
    """Two generations of 4 candidates on 2 s episodes, with the evenly spaced code, saved."""
    out = tmp_path_factory.mktemp("cmaes") / "tiny.npz"
    return train_cmaes("scenario2", 0.5, code="even", budget_transitions=int(2 * _generation(SHORT, 4)),
                       popsize=4, hidden=5, seed=3, world=SHORT, out=out)


# ---------------------------------------------------------------------------- the network
def test_zero_weights_keep_every_genome() -> None:
    net = NetworkSettings()
    res = run_episodes(NeuroevoPolicy(np.zeros(net.n_params), net), "scenario1", 0.0, [4, 5], SHORT,
                       record_genomes=True, optimality_gap=False)
    first, last = res.genomes[:, 0], res.genomes[:, -1]
    lo, hi = (1 - GENOME_CLIP) / 2, (1 + GENOME_CLIP) / 2
    # every robot fired (about 20 loops each), and its genome only went through the clip
    assert np.allclose(last, np.clip(first, lo, hi), rtol=0, atol=1e-12)


def test_flat_layout_and_forward_pass() -> None:
    net = NetworkSettings(code="random", hidden=3)
    F, H = net.n_inputs, 3
    assert net.n_params == F * H + 2 * H + 1 and F == 12  # 11 genome-only features + the code
    theta = np.arange(2 * net.n_params, dtype=np.float64).reshape(2, -1) / 100.0
    W1, b1, w2, b2 = unpack(theta, net)
    assert W1.shape == (2, F, H) and b1.shape == (2, H) and w2.shape == (2, H) and b2.shape == (2,)
    feats = np.random.default_rng(0).uniform(-1, 1, (5, F))
    x = np.array([0.1, 0.5, 0.9, 0.0, 1.0])
    cand = np.array([0, 1, 1, 0, 1])
    got = genome_update(x, feats, (W1, b1, w2, b2), cand)
    for k in range(5):  # one robot at a time, written out
        c = cand[k]
        d = np.tanh(feats[k] @ W1[c] + b1[c]) @ w2[c] + b2[c]
        z = np.arctanh(np.clip(2 * x[k] - 1, -GENOME_CLIP, GENOME_CLIP))
        assert got[k] == pytest.approx((np.tanh(z + d) + 1) / 2, rel=1e-12)


def test_act_sets_only_firing_genomes_and_keeps_y_rho_fixed() -> None:
    net = NetworkSettings(hidden=4)
    theta = np.random.default_rng(1).normal(0, 0.5, net.n_params)
    pol = NeuroevoPolicy(theta, net)
    pol.reset(1, 3, [7])
    fires = np.array([[True, False, True]])
    inbox = np.zeros((1, 3, 2, 4))
    inbox[0, 0, 0] = (0.7, 0.9, 1.0, 0.0)
    view = LoopView(fires, np.array([[0.2, 0.4, 0.6]]), np.array([[0.5, 0.5, 0.1]]), np.full((1, 3), -1.0),
                    np.full((1, 3), 3.0), np.array([[1, 0, 0]], dtype=np.int32), inbox)
    x, y, rho = pol.act(view)
    assert x[0, 1] == 0.4 and x[0, 0] != 0.2 and x[0, 2] != 0.6
    assert np.all(y == 1.0) and np.all(rho == 0.0)


def test_codes_follow_the_episode_seed() -> None:
    net = NetworkSettings(code="even")
    pol = NeuroevoPolicy(np.zeros((3, net.n_params)), net, episodes_per_candidate=2)
    pol.reset(6, 20, [11, 12] * 3)
    codes = pol.codes[..., 0]
    for b in range(6):
        assert np.array_equal(np.sort(codes[b]), ((np.arange(20) + 0.5) / 20).astype(np.float32))
    assert np.array_equal(codes[0], codes[2]) and np.array_equal(codes[1], codes[5])  # common random numbers
    assert not np.array_equal(codes[0], codes[1])
    assert pol.candidate[:, 0].tolist() == [0, 0, 1, 1, 2, 2]


# ---------------------------------------------------------------------------- evaluation
def test_candidate_scores_the_same_alone_and_in_a_population_batch() -> None:
    net = NetworkSettings(code="random")
    pop = np.random.default_rng(2).normal(0, 0.3, (4, net.n_params))
    seeds = [21, 22]
    together, loops = evaluate_population(pop, net, "scenario2", 0.5, seeds, SHORT)
    alone = [evaluate_population(pop[k:k + 1], net, "scenario2", 0.5, seeds, SHORT) for k in range(4)]
    assert np.array_equal(together, np.concatenate([a[0] for a in alone]))  # bit for bit
    assert loops == sum(a[1] for a in alone)
    # the counted loops are close to the expected count (Exp(0.1 s) loops: Poisson noise)
    assert loops == pytest.approx(_generation(SHORT, 4), rel=0.1)


def test_same_seed_same_weights_bit_for_bit(tiny) -> None:
    again = train_cmaes("scenario2", 0.5, code="even", budget_transitions=int(2 * _generation(SHORT, 4)),
                        popsize=4, hidden=5, seed=3, world=SHORT)
    other = train_cmaes("scenario2", 0.5, code="even", budget_transitions=int(2 * _generation(SHORT, 4)),
                        popsize=4, hidden=5, seed=4, world=SHORT)
    assert np.array_equal(tiny.mean_weights, again.mean_weights)
    assert np.array_equal(tiny.best_weights, again.best_weights)
    for k in ("robot_transitions", "mean_fitness", "best_fitness", "sigma"):
        assert np.array_equal(tiny.curve[k], again.curve[k])
    assert not np.array_equal(tiny.mean_weights, other.mean_weights)


def test_numpy_global_generator_is_left_alone() -> None:
    np.random.seed(123)
    expected = np.random.rand()
    np.random.seed(123)
    train_cmaes("scenario1", 0.0, budget_transitions=int(_generation(SHORT, 2)), popsize=2, hidden=2,
                world=SHORT)
    assert np.random.rand() == expected


def test_budget_counts_robot_control_loops(tiny) -> None:
    c = tiny.curve
    assert c["generation"].tolist() == [1.0, 2.0] and tiny.settings["generations"] == 2
    assert c["robot_transitions"][-1] == tiny.robot_transitions == tiny.settings["robot_transitions"]
    per = np.diff(np.concatenate([[0.0], c["robot_transitions"]]))
    assert per == pytest.approx([_generation(SHORT, 4)] * 2, rel=0.1)
    assert np.all(c["best_fitness"] >= c["mean_fitness"]) and np.all(np.diff(c["best_so_far"]) >= 0)
    assert tiny.best_fitness == c["best_so_far"][-1]


@pytest.mark.slow
def test_cmaes_improves_on_identity_and_random_weights() -> None:
    """Scenario 1 at w = 0: team fitness = sum_n f(x_n) with f's optimum at 0.6 (20 for N = 20).
    The identity policy (all-zero weights, which is also the initial CMA-ES mean's behaviour)
    keeps the U(0, 1) initial genomes; random networks mostly drive every genome to an edge."""
    net = NetworkSettings()
    world, held_out = TEN_S, list(range(900, 906))
    for seed in (0, 1, 2):
        res = train_cmaes("scenario1", 0.0, budget_transitions=int(5 * _generation(world, 8)), popsize=8,
                          seed=seed, world=world)
        assert res.settings["generations"] == 5
        rng = np.random.default_rng([seed, 99])
        rand = np.vstack([rng.normal(0.0, 0.5, (8, net.n_params)),   # N(0, 0.5^2) networks
                          initial_mean(net, seed) + rng.normal(0.0, 0.1, (8, net.n_params))])  # generation 1
        pop = np.vstack([res.best_weights, res.mean_weights, np.zeros(net.n_params), rand])
        fit, _ = evaluate_population(pop, net, "scenario1", 0.0, held_out, world)
        best, mean, identity, random_ = fit[0], fit[1], fit[2], fit[3:].mean()
        # Margin 1.5 = ~2.5 standard errors of a 6-episode mean of the identity's team fitness (one
        # episode's std ~1.4: a sum of 20 f(x), x ~ U(0, 1)). Runs are deterministic (same seed,
        # same weights); measured: best 17.7-18.9, mean 10.1-18.1, identity 7.2, random <= 5.
        for name, value in (("best", best), ("mean", mean)):
            assert value > identity + 1.5, (seed, name, fit)
            assert value > random_ + 1.5, (seed, name, fit)


# ---------------------------------------------------------------------------- the model file
def test_saved_model_loads_through_make_policy_and_acts_identically(tiny) -> None:
    path = tiny.model_path
    assert path is not None and path.suffix == ".npz"
    model = read_model(path)
    assert np.array_equal(model["mean_weights"], tiny.mean_weights)
    assert model["settings"]["network"] == {"code": "even", "hidden": 5}
    assert np.array_equal(model["curve"]["mean_fitness"], tiny.curve["mean_fitness"])
    for weights in ("mean", "best"):
        loaded = make_policy(f"cmaes:{path}", weights=weights)
        direct = run_episodes(tiny.policy(weights), "scenario2", 0.5, [31, 32], SHORT,
                              optimality_gap=False, final_genomes=True)
        again = run_episodes(loaded, "scenario2", 0.5, [31, 32], SHORT, optimality_gap=False,
                             final_genomes=True)
        assert np.array_equal(direct.final_genomes, again.final_genomes)
        assert np.array_equal(direct.metrics["mean_total"], again.metrics["mean_total"])
        d = loaded.describe()
        assert d["algorithm"] == f"cmaes:{path.name}" and d["code"] == "even" and d["weights"] == weights
    assert make_policy(f"cmaes:{path}").describe()["weights"] == "best"


def test_bad_model_files(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="does not exist"):
        make_policy(f"cmaes:{tmp_path / 'missing.npz'}")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a CMA-ES swarm model"):
        load_cmaes_policy(tmp_path / "junk.npz")
    np.savez(tmp_path / "other.npz", format=np.array("something else"))
    with pytest.raises(ValueError, match=f"format '{FORMAT}'"):
        load_cmaes_policy(tmp_path / "other.npz")
    # an entry that would need pickle is refused, never unpickled
    np.savez(tmp_path / "pickled.npz", format=np.array(FORMAT), version=np.array(1),
             settings=np.array([{"network": {}}], dtype=object),
             mean_weights=np.zeros(3), best_weights=np.zeros(3))
    with pytest.raises(ValueError, match="not a CMA-ES swarm model"):
        load_cmaes_policy(tmp_path / "pickled.npz")
    np.savez(tmp_path / "short.npz", format=np.array(FORMAT), version=np.array(1),
             settings=np.array(json.dumps({"network": {"code": "none", "hidden": 4}})),
             mean_weights=np.zeros(3), best_weights=np.zeros(3))
    with pytest.raises(ValueError, match=r"best_weights has shape \[3\].*needs \[53\]"):
        load_cmaes_policy(tmp_path / "short.npz")


def test_bad_inputs_name_the_value_and_the_range(tiny) -> None:
    gen = int(_generation(SHORT, 4))
    cases = [({"popsize": 1}, r"popsize must be an integer in \[2, 4096\], got 1"),
             ({"code": "onehot"}, r"code must be one of 'none', 'even', 'random', got 'onehot'"),
             ({"hidden": 0}, r"hidden must be an integer in \[1, 256\], got 0"),
             ({"sigma0": 0.0}, r"sigma0 must be a number in \(0, inf\), got 0.0"),
             ({"episodes_per_candidate": 0}, r"episodes_per_candidate must be an integer in \[1, 1024\]"),
             ({"seed": -1}, r"seed must be an integer in \[0, inf\), got -1"),
             ({"budget_transitions": gen // 2}, rf"at least one generation.* = {gen}, got {gen // 2}"),
             ({"world": "async"}, "world must be a WorldConfig, got str")]
    for kwargs, message in cases:
        with pytest.raises(ValueError, match=message):
            train_cmaes("scenario1", 0.0, **{"budget_transitions": gen, "popsize": 4, "world": SHORT,
                                             **kwargs})
    with pytest.raises(ValueError, match=r"w must be a number in \[0, 1\], got 1.5"):
        train_cmaes("scenario1", 1.5, world=SHORT)
    net = NetworkSettings()
    with pytest.raises(ValueError, match=rf"weights must have shape \[P, {net.n_params}\]"):
        NeuroevoPolicy(np.zeros(7), net)
    with pytest.raises(ValueError, match="weights must be finite"):
        NeuroevoPolicy(np.full(net.n_params, np.nan), net)
    pop = NeuroevoPolicy(np.zeros((3, net.n_params)), net, episodes_per_candidate=2)
    with pytest.raises(ValueError, match="needs n_envs = 6 environments in one batch, got 4"):
        pop.reset(4, 20, [0, 1, 2, 3])
    with pytest.raises(ValueError, match="weights must be one of 'best', 'mean', got 'worst'"):
        make_policy(f"cmaes:{tiny.model_path}", weights="worst")


# ---------------------------------------------------------------------------- the command line
def test_train_cmaes_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from swarm_ta_cli.cli import main

    out = tmp_path / "cli.npz"
    budget = str(int(_generation(WorldConfig(duration_s=1.0), 2)))
    assert main(["train-cmaes", "--scenario", "scenario1", "--w", "0", "--code", "random", "--popsize", "2",
                 "--hidden", "3", "--duration", "1", "--budget", budget, "--out", str(out), "--json",
                 "--no-progress"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["generations"] == 1 and summary["code"] == "random" and out.is_file()
    assert main(["run", "--algorithm", f"cmaes:{out}", "--scenario", "scenario1", "--w", "0", "--seeds", "2",
                 "--duration", "1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)
    assert main(["train-cmaes", "--w", "2", "--out", str(out)]) == 2
    assert "--w must be a number in [0, 1], got 2.0" in capsys.readouterr().err
    assert main(["train-cmaes", "--popsize", "1", "--out", str(out)]) == 2
    assert "--popsize must be an integer in [2, 4096], got 1" in capsys.readouterr().err
