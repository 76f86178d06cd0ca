"""``swarm-ta run`` / ``swarm-ta animate`` (swarm_ta_cli/commands/run.py, animate.py, on
agents/command.py) and the trajectory figure (agents/plots.py).

Every command is called in-process through the real dispatcher ``swarm_ta_cli.cli.main``; the
episodes are 1-2 s of simulated time so the whole file runs in seconds.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from PIL import Image

import agents.command as command
import agents.plots as plots
from agents.loop import run_episodes
from agents.plots import plot_genome_trajectories
from agents.registry import make_policy
from swarm_ta_cli.cli import main
from swarm_ta_env.config import WorldConfig
from swarm_ta_env.sim import layout as L
from swarm_ta_env.sim.metrics import METRIC_NAMES

CELL = ["--algorithm", "biobjective_ee", "--scenario", "scenario2", "--w", "0.5", "--duration", "2"]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def invoke(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    """Exit status, stdout and stderr of ``swarm-ta argv...`` (argparse errors included)."""
    try:
        rc = main(list(argv))
    except SystemExit as exc:  # argparse rejects malformed options by exiting
        rc = exc.code
    out, err = capsys.readouterr()
    return int(rc or 0), out, err


def strict_json(text: str) -> dict:
    """Parse ``text`` as one JSON document, rejecting the non-standard NaN / Infinity tokens."""
    def reject(token: str) -> None:
        raise AssertionError(f"invalid JSON constant {token}")
    return json.loads(text, parse_constant=reject)


def run_json(capsys, *extra: str) -> dict:
    rc, out, _ = invoke(capsys, "run", *CELL, "--json", *extra)
    assert rc == 0
    return strict_json(out)


# ---------------------------------------------------------------------------- run --json
def test_json_has_config_runs_summary_and_the_requested_seeds(capsys):
    d = run_json(capsys, "--seeds", "3", "--seed-offset", "5")
    assert set(d) == {"config", "runs", "summary"}
    assert [r["seed"] for r in d["runs"]] == [5, 6, 7]
    metric_keys = set(METRIC_NAMES) | ({"optimality_gap"} if "optimality_gap" in d["summary"] else set())
    for r in d["runs"]:
        assert set(r) == {"seed"} | metric_keys
    assert set(d["summary"]) == metric_keys
    c = d["config"]
    assert (c["algorithm"], c["scenario"], c["w"], c["duration_s"]) == ("biobjective_ee", "scenario2",
                                                                        0.5, 2.0)
    assert (c["n_seeds"], c["seed_offset"]) == (3, 5)


def test_summary_means_are_the_means_of_the_runs(capsys):
    d = run_json(capsys, "--seeds", "4")
    for name, s in d["summary"].items():
        values = np.array([r[name] for r in d["runs"]])
        assert s["mean"] == pytest.approx(values.mean(), rel=1e-12, abs=1e-12), name
        assert s["ci_low"] <= s["mean"] <= s["ci_high"], name
        # 4 runs that are not all equal give an interval of non-zero width
        assert (s["ci_high"] > s["ci_low"]) == (values.std() > 0), name


@pytest.mark.parametrize("options, world, policy_kwargs, noise", [
    ([], {}, {}, None),
    (["--n-robots", "7", "--comm-range", "0.1", "--dt", "0.02", "--message-model", "snapshot",
      "--control", "sync", "--noise", "0.1", "--sigma-exp", "0.05"],
     {"n_robots": 7, "comm_range_m": 0.1, "dt_s": 0.02, "message_model": "snapshot",
      "control": "sync"}, {"sigma_exp": 0.05}, 0.1),
])
def test_runs_equal_run_episodes_with_the_same_settings(capsys, options, world, policy_kwargs, noise):
    d = run_json(capsys, "--seeds", "3", "--seed-offset", "2", *options)
    from swarm_ta_env.scenarios import make_scenario

    expected = run_episodes("biobjective_ee", make_scenario("scenario2", noise_std=noise), 0.5, 3,
                            WorldConfig(duration_s=2.0, **world), seed_offset=2,
                            policy_kwargs=policy_kwargs)
    for k, v in world.items():
        assert d["config"][k] == v
    assert d["config"]["noise_std"] == (noise or 0.0)
    for name in METRIC_NAMES:
        np.testing.assert_array_equal([r[name] for r in d["runs"]], expected.metrics[name], err_msg=name)


def test_a_single_run_gives_null_interval_and_valid_json(capsys):
    d = run_json(capsys, "--seeds", "1")  # strict_json fails on a NaN token
    assert len(d["runs"]) == 1
    assert d["summary"]["peak_total"]["ci_low"] is None
    assert d["summary"]["peak_total"]["ci_high"] is None
    assert d["summary"]["peak_total"]["mean"] == d["runs"][0]["peak_total"]


def test_same_command_twice_gives_identical_json(capsys):
    first = invoke(capsys, "run", *CELL, "--seeds", "3", "--json")
    second = invoke(capsys, "run", *CELL, "--seeds", "3", "--json")
    assert first[0] == second[0] == 0
    assert first[1] == second[1]


def test_table_names_the_settings_and_matches_the_json_summary(capsys):
    summary = run_json(capsys, "--seeds", "3")["summary"]
    rc, out, _ = invoke(capsys, "run", *CELL, "--seeds", "3")
    assert rc == 0
    lines = out.strip().splitlines()
    for token in ("biobjective_ee", "scenario2", "w = 0.5", "3 seeds", "2 s"):
        assert token in lines[0]
    rows = {ln.split()[0]: ln for ln in lines[2:]}
    assert set(rows) == set(summary)
    for name, s in summary.items():
        mean, lo, hi = (float(t.strip("[],")) for t in rows[name].split()[1:4])
        # the table prints 4 decimals: equal to the JSON values within half a unit of the last one
        for printed, exact in ((mean, s["mean"]), (lo, s["ci_low"]), (hi, s["ci_high"])):
            assert printed == pytest.approx(exact, abs=5.1e-5), name


# ---------------------------------------------------------------------------- run --out
@pytest.mark.parametrize("ext", [".csv", ".parquet"])
def test_out_writes_one_row_per_run_equal_to_the_json(capsys, tmp_path, ext):
    path = tmp_path / f"rows{ext}"
    rc, out, err = invoke(capsys, "run", *CELL, "--seeds", "3", "--json", "--out", str(path))
    assert rc == 0
    d = strict_json(out)  # the note about the file went to stderr
    assert str(path) in err
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left behind
    df = pd.read_csv(path) if ext == ".csv" else pd.read_parquet(path)
    assert len(df) == 3
    assert {"seed", *METRIC_NAMES} <= set(df.columns)
    assert df["seed"].tolist() == [r["seed"] for r in d["runs"]]
    for name in METRIC_NAMES:
        # CSV stores the shortest round-trip repr; allow the last-ulp parsing difference
        np.testing.assert_allclose(df[name].to_numpy(), [r[name] for r in d["runs"]], rtol=1e-12,
                                   err_msg=name)
    assert (df["algorithm"] == "biobjective_ee").all() and (df["w"] == 0.5).all()


# ---------------------------------------------------------------------------- bad input
BAD_RUN_ARGS = [
    (["--algorithm", "nope"], ("nope",)),
    (["--scenario", "scenario9"], ("scenario9",)),
    (["--w", "1.5"], ("--w", "1.5", "[0, 1]")),
    (["--w", "-0.1"], ("--w", "-0.1")),
    (["--seeds", "0"], ("--seeds", "got 0")),
    (["--seeds", "two"], ("--seeds", "two")),
    (["--seed-offset", "-1"], ("--seed-offset", "-1")),
    (["--duration", "-5"], ("--duration", "-5")),
    (["--dt", "0"], ("--dt", "got 0")),
    (["--n-robots", "0"], ("--n-robots", "got 0")),
    (["--comm-range", "-1"], ("--comm-range", "-1")),
    (["--noise", "-0.1"], ("--noise", "-0.1")),
    (["--sigma-exp", "-0.5"], ("--sigma-exp", "-0.5")),
    (["--message-model", "shout"], ("shout", "inbox", "snapshot")),
    (["--control", "never"], ("never",)),
    (["--out", "{tmp}/rows.txt"], ("rows.txt", ".csv", ".parquet")),
    (["--out", "{tmp}/missing/rows.csv"], ("missing",)),
    (["--trajectory", "{tmp}/traj.jpg"], ("traj.jpg", ".png")),
]


@pytest.mark.parametrize("extra, tokens", BAD_RUN_ARGS, ids=[" ".join(a[0]) for a in BAD_RUN_ARGS])
def test_bad_run_arguments_exit_with_a_one_line_message(capsys, tmp_path, extra, tokens):
    extra = [a.replace("{tmp}", str(tmp_path)) for a in extra]
    base = ["run", "--algorithm", "biobjective_ee", "--scenario", "scenario2", "--w", "0.5",
            "--duration", "1", "--seeds", "1"]
    rc, out, err = invoke(capsys, *base, *extra)  # a repeated option: argparse keeps the last
    assert rc == 2
    assert out == ""
    assert "Traceback" not in err
    message = err.strip().splitlines()[-1]
    assert "error:" in message
    for token in tokens:
        assert token in message, (token, message)
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_sb3_names_reach_the_registry_unchanged(capsys, monkeypatch):
    seen: list[str] = []

    def fake_make_policy(name, **kwargs):
        seen.append(name)
        return make_policy("static")

    monkeypatch.setattr(command, "make_policy", fake_make_policy)
    rc, out, _ = invoke(capsys, "run", *CELL, "--algorithm", "sb3:models/ppo run.zip", "--seeds", "1",
                        "--json")
    assert rc == 0 and seen == ["sb3:models/ppo run.zip"]
    assert strict_json(out)["config"]["algorithm"] == "static"


# ---------------------------------------------------------------------------- trajectory figure
@pytest.fixture(scope="module")
def recorded():
    """One 2 s episode with every genome and xbar recorded."""
    return run_episodes("biobjective_ee", "scenario2", 0.5, [3], WorldConfig(duration_s=2.0),
                        record_series=True, record_genomes=True, optimality_gap=False)


def test_trajectory_figure_plots_the_given_arrays(recorded, tmp_path):
    genomes, xbar = recorded.genomes[0], recorded.series[0, L.S_XBAR]
    path = tmp_path / "traj.png"
    fig = plot_genome_trajectories(recorded.times_s, genomes, xbar, 0.8, "my title", path=path)
    top, bottom = fig.axes
    assert len(top.lines) == genomes.shape[1]
    for n, line in enumerate(top.lines):
        np.testing.assert_array_equal(line.get_xdata(), recorded.times_s)
        np.testing.assert_array_equal(line.get_ydata(), genomes[:, n])
    assert len({line.get_color() if isinstance(line.get_color(), str) else tuple(line.get_color())
                for line in top.lines}) == genomes.shape[1]  # one colour per robot
    series = [ln for ln in bottom.lines if len(ln.get_ydata()) == xbar.size]
    assert len(series) == 1
    np.testing.assert_array_equal(series[0].get_ydata(), xbar)
    (optimum,) = [ln for ln in bottom.lines if ln is not series[0]]
    assert list(optimum.get_ydata()) == [0.8, 0.8] and optimum.get_linestyle() == "--"
    assert any("0.8" in t.get_text() for t in bottom.get_legend().get_texts())
    assert fig.get_suptitle() == "my title"
    assert path.read_bytes()[:8] == PNG_MAGIC


def test_trajectory_figure_without_optimum_and_bad_shapes(recorded):
    fig = plot_genome_trajectories(recorded.times_s, recorded.genomes[0],
                                   recorded.series[0, L.S_XBAR], None, "t")
    assert len(fig.axes[1].lines) == 1
    with pytest.raises(ValueError, match="shapes"):
        plot_genome_trajectories(recorded.times_s[:-1], recorded.genomes[0],
                                 recorded.series[0, L.S_XBAR], 0.8, "t")


def test_run_trajectory_draws_the_first_seed(capsys, tmp_path, monkeypatch, recorded):
    drawn = {}
    real = plots.plot_genome_trajectories  # agents.command imports it when --trajectory asks

    def spy(times_s, genomes, xbar, g_optimum, title, path=None):
        drawn.update(genomes=np.array(genomes), xbar=np.array(xbar), g_optimum=g_optimum, title=title)
        return real(times_s, genomes, xbar, g_optimum, title, path=path)

    monkeypatch.setattr(plots, "plot_genome_trajectories", spy)
    path = tmp_path / "traj.png"
    rc, _, _ = invoke(capsys, "run", *CELL, "--seeds", "2", "--seed-offset", "3", "--trajectory",
                      str(path))
    assert rc == 0
    np.testing.assert_array_equal(drawn["genomes"], recorded.genomes[0])  # seed 3, the first one
    # xbar is the true mean of the drawn genomes at every tick
    np.testing.assert_allclose(drawn["xbar"], drawn["genomes"].mean(axis=1), rtol=0, atol=1e-12)
    assert drawn["g_optimum"] == 0.8
    for token in ("biobjective_ee", "scenario2", "w = 0.5", "seed 3"):
        assert token in drawn["title"]
    assert path.read_bytes()[:8] == PNG_MAGIC


# ---------------------------------------------------------------------------- animate
def gif_frames(path: Path) -> tuple[int, list[np.ndarray], int]:
    with Image.open(path) as im:
        assert im.format == "GIF"
        frames = []
        for i in range(im.n_frames):
            im.seek(i)
            frames.append(np.asarray(im.convert("RGB")))
        return im.n_frames, frames, im.info["duration"]


@pytest.mark.parametrize("every, expected_frames", [("25", 5), ("30", 5), (None, 11)])
def test_animate_writes_one_frame_every_k_ticks(capsys, tmp_path, every, expected_frames):
    path = tmp_path / "run.gif"
    options = [] if every is None else ["--every", every]
    rc, out, _ = invoke(capsys, "animate", *CELL[:-1], "1", "--seed", "4", "--fps", "5", *options,
                        "--out", str(path))
    assert rc == 0 and str(path) in out
    n, frames, duration_ms = gif_frames(path)
    # 1 s at dt 0.01 s = 100 ticks; frames at ticks 0, K, 2K, ... and the last tick 100
    # (K = 25: 0..100 step 25; K = 30: 0, 30, 60, 90, 100; default K = 10 ticks = 0.1 s)
    assert n == expected_frames
    assert duration_ms == 200  # 5 fps
    assert not np.array_equal(frames[0], frames[-1])  # robots moved / xbar grew


def test_animate_mp4_without_ffmpeg_is_a_one_line_error_naming_the_suffix(capsys, tmp_path, monkeypatch):
    import agents.animation

    monkeypatch.setattr(agents.animation, "ffmpeg_path", lambda: None)
    rc, out, err = invoke(capsys, "animate", *CELL, "--out", str(tmp_path / "run.mp4"))
    assert rc == 2 and out == "" and "Traceback" not in err
    assert "'.mp4' needs ffmpeg" in err.strip().splitlines()[-1]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("extra, token", [(["--out", "{tmp}/run.avi"], ".avi"),
                                          (["--every", "0"], "--every"),
                                          (["--fps", "0"], "--fps"),
                                          (["--seed", "-2"], "--seed")])
def test_bad_animate_arguments(capsys, tmp_path, extra, token):
    extra = [a.replace("{tmp}", str(tmp_path)) for a in extra]
    rc, out, err = invoke(capsys, "animate", *CELL, "--out", str(tmp_path / "ok.gif"), *extra)
    assert rc == 2 and out == "" and "Traceback" not in err
    assert token in err.strip().splitlines()[-1]
    assert list(tmp_path.iterdir()) == []
