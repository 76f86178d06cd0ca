"""``swarm-ta pareto`` through swarm_ta_cli.cli.main (swarm_ta_cli/commands/pareto.py,
swarm_ta_env/pareto/report.py)."""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import pytest

from swarm_ta_cli.cli import main
from swarm_ta_env.pareto import best_total

FAST_NSGA = ["--pop", "20", "--gens", "10"]


def run_json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:
    assert main(["pareto", *argv, "--json"]) == 0
    out = capsys.readouterr().out
    return json.loads(out)  # exactly one JSON object: json.loads rejects trailing text


def test_json_exact(capsys: pytest.CaptureFixture[str]) -> None:
    report = run_json(capsys, "--scenario", "scenario1", "--w", "0.5", "--grid", "200")
    assert {"scenario", "method", "front", "best_total"} <= report.keys()
    assert report["scenario"] == "scenario1" and report["method"] == "exact"
    assert report["best_total"] == pytest.approx(best_total("scenario1", 0.5, grid=200))
    front = report["front"]
    assert len(front) > 10 and all(len(p) == 2 for p in front)
    assert front[0][0] < front[-1][0] and front[0][1] > front[-1][1]


def test_json_both_has_both_fronts_and_quality(capsys: pytest.CaptureFixture[str]) -> None:
    report = run_json(capsys, "--scenario", "scenario2", "--method", "both", "--w", "0.3",
                      "--grid", "200", *FAST_NSGA)
    assert set(report["fronts"]) == {"exact", "nsga2"}
    assert set(report["best_total"]) == {"exact", "nsga2"}
    assert report["igd"] > 0 and 0 < report["hv"] <= report["hv_exact"] + 0.01
    assert report["hv_ref"] == [0.0, 0.0]


def test_table_csv_and_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out, plot = tmp_path / "front.csv", tmp_path / "front.png"
    assert main(["pareto", "--scenario", "scenario1", "--method", "both", "--grid", "100", *FAST_NSGA,
                 "--w", "0.4", "--out", str(out), "--plot", str(plot)]) == 0
    text = capsys.readouterr().out
    assert "w=0.25" in text and "w=0.4" in text and "IGD" in text and "HV" in text
    with out.open() as fh:
        rows = list(csv.DictReader(fh))
    assert set(rows[0]) == {"method", "local", "global"}
    assert {r["method"] for r in rows} == {"exact", "nsga2"}
    assert plot.stat().st_size > 1000 and plot.read_bytes()[:4] == b"\x89PNG"


def test_user_scenario_from_a_module(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "my_landscapes.py").write_text(
        "import numpy as np\n"
        "from swarm_ta_env.scenarios import Scenario\n"
        "mine = Scenario('mine', f=lambda x: 1.0 - (x - 0.25) ** 2, g=lambda m: np.sin(np.pi * m))\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    report = run_json(capsys, "--scenario", "my_landscapes:mine", "--n-robots", "6", "--grid", "400",
                      "--w", "0")
    assert report["best_total"] == pytest.approx(6.0, abs=1e-12)
    sys.modules.pop("my_landscapes", None)


@pytest.mark.parametrize(("argv", "needle"), [
    (["--scenario", "nope"], "'nope'"),
    (["--scenario", "scenario1", "--w", "1.5"], "w must be a number in [0, 1], got 1.5"),
    (["--scenario", "scenario1", "--grid", "0"], "grid must be an integer in [1, 100000], got 0"),
    (["--scenario", "scenario1", "--n-robots", "0"], "n_robots must be an integer in [1, inf), got 0"),
    (["--scenario", "scenario1", "--method", "simplex"], "got 'simplex'"),
    (["--scenario", "scenario1", "--method", "nsga2", "--pop", "1"], "pop_size must be an integer"),
    (["--scenario", "scenario1", "--out", "/no/such/dir/f.csv"], "'/no/such/dir/f.csv'"),
    (["--scenario", "no_such_module_xyz:thing"], "no_such_module_xyz"),
])
def test_bad_arguments_exit_nonzero_naming_the_value(argv: list[str], needle: str,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["pareto", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and needle in err
    assert err.count("\n") == 1  # one line, no traceback


def test_non_numeric_argument_is_an_argparse_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["pareto", "--scenario", "scenario1", "--grid", "many"])
    assert exc.value.code == 2 and "'many'" in capsys.readouterr().err
