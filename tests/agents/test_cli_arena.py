"""``--arena-side`` on ``swarm-ta run`` / ``animate`` and ``arena_side_m`` / ``grid.n_robots``
in experiment TOML (SPEC section 9: keep the density, side = 2 sqrt(N / 20) m)."""

from __future__ import annotations

import json
import math

import pytest

from benchmarks.experiments.definitions import from_dict, load_definition, parse_definition
from swarm_ta_cli.cli import main
from swarm_ta_env.config import density_side_m, resolve_arena_side

CELL = ["--algorithm", "baseline_ee", "--scenario", "scenario2", "--w", "0.5", "--duration", "0.5",
        "--seeds", "1", "--json"]


def _run(capsys, *extra: str) -> tuple[int, dict | None, str]:
    try:
        rc = main(["run", *CELL, *extra])
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    return int(rc or 0), (json.loads(out) if rc == 0 else None), err


def test_density_side_keeps_five_robots_per_square_metre():
    for n in (1, 20, 80, 2000, 100_000, 1_000_000):
        side = density_side_m(n)
        assert n / side**2 == pytest.approx(5.0, rel=1e-12)
    assert density_side_m(20) == 2.0 and density_side_m(80) == 4.0


@pytest.mark.parametrize(("extra", "side"), [
    (["--arena-side", "3.5"], 3.5),
    (["--arena-side", "auto", "--n-robots", "80"], 4.0),
    (["--arena-side", "AUTO", "--n-robots", "500"], 2 * math.sqrt(25)),
    (["--n-robots", "80"], 2.0),               # without the option the side stays the default
])
def test_run_uses_the_requested_arena(capsys, extra, side):
    rc, d, _ = _run(capsys, *extra)
    assert rc == 0
    assert d["config"]["arena_side_m"] == pytest.approx(side, rel=1e-12)


@pytest.mark.parametrize("bad", ["0", "-1", "nan", "inf", "big", ""])
def test_bad_arena_side_names_option_value_and_range(capsys, bad):
    rc, _, err = _run(capsys, "--arena-side", bad)
    assert rc == 2
    assert "--arena-side" in err and repr(bad) in err and "(0, inf)" in err and "'auto'" in err


def test_auto_with_a_bad_swarm_size_names_n_robots(capsys):
    rc, _, err = _run(capsys, "--arena-side", "auto", "--n-robots", "0")
    assert rc == 2 and "--n-robots" in err


def test_animate_accepts_arena_side(capsys, tmp_path):
    out = tmp_path / "a.gif"
    rc = main(["animate", "--algorithm", "baseline_ee", "--scenario", "scenario1", "--w", "0.5",
               "--duration", "0.2", "--n-robots", "45", "--arena-side", "auto", "--out", str(out)])
    assert rc == 0 and out.stat().st_size > 0
    capsys.readouterr()
    rc = main(["animate", "--algorithm", "baseline_ee", "--scenario", "scenario1", "--w", "0.5",
               "--arena-side", "-2", "--out", str(out)])
    assert rc == 2 and "--arena-side" in capsys.readouterr().err


def test_resolve_arena_side_rejects_non_numbers():
    with pytest.raises(ValueError, match="arena_side_m must be a number in \\(0, inf\\) or 'auto', got True"):
        resolve_arena_side(True, 20)
    assert resolve_arena_side(" auto ", 180) == pytest.approx(6.0)


# ---------------------------------------------------------------------------- TOML
def _definition(world=None, **grid):
    g = {"scenario": ["scenario2"], "algorithm": ["baseline_ee"], **grid}
    return {"id": "t", "seeds": 1, "duration_s": 1.0, "grid": g, "world": world or {}}


def test_toml_auto_arena_scales_with_each_swarm_size():
    d = parse_definition(_definition({"arena_side_m": "auto"}, n_robots=[20, 500, 2000]))
    worlds = [d.world_config(c) for c in d.cells()]
    assert [w.n_robots for w in worlds] == [20, 500, 2000]
    assert [w.arena_side_m for w in worlds] == pytest.approx([2.0, 10.0, 20.0])
    assert [c.cell_id.rsplit("/", 1)[1] for c in d.cells()] == ["N=20", "N=500", "N=2000"]
    assert from_dict(d.to_dict()) == d and from_dict(d.to_dict()).hash() == d.hash()


def test_toml_fixed_arena_side_and_world_swarm_size():
    d = parse_definition(_definition({"arena_side_m": 3.0, "n_robots": 40}))
    (cell,) = d.cells()
    w = d.world_config(cell)
    assert (w.n_robots, w.arena_side_m) == (40, 3.0)
    assert "/N=" not in cell.cell_id   # no size axis: the cell id of older definitions


def test_definitions_without_a_size_axis_keep_their_hash():
    d = load_definition("w_sweep_s1")
    assert "n_robots" not in d.results_key()
    old = d.to_dict()
    del old["n_robots"]             # a definition.json written before the axis existed
    assert from_dict(old) == d


@pytest.mark.parametrize(("world", "grid", "tokens"), [
    ({"arena_side_m": "huge"}, {}, ("arena_side_m", "'huge'", "(0, inf)")),
    ({"arena_side_m": 0}, {}, ("arena_side_m", "0", "(0, inf)")),
    ({}, {"n_robots": [20, 0]}, ("grid.n_robots", "0", "[1, inf)")),
    ({"n_robots": 30}, {"n_robots": [20]}, ("n_robots", "both")),
])
def test_bad_toml_sizes_are_named(world, grid, tokens):
    with pytest.raises(ValueError) as exc:
        parse_definition(_definition(world, **grid))
    for t in tokens:
        assert t in str(exc.value)
