"""Experiment definitions: the shipped seven load, validate, hash and shrink (quick)."""

from __future__ import annotations

import pytest

from agents.rule_based import DEFAULT_SIGMA_EXP
from benchmarks.experiments.definitions import (
    EXPERIMENT_IDS,
    builtin_definitions,
    from_dict,
    load_definition,
    parse_definition,
)


def _base(**grid):
    g = {"scenario": ["scenario1"], "algorithm": ["baseline_ee"], **grid}
    return {"id": "t", "seeds": 2, "duration_s": 2.0, "grid": g}


def test_builtins_match_spec_section_7():
    defs = {d.id: d for d in builtin_definitions()}
    assert tuple(defs) == EXPERIMENT_IDS
    s1 = defs["w_sweep_s1"]
    # 0, 0.02, ..., 1 exactly (51 values; 0.5 must be a grid point, not 0.5000000001)
    assert len(s1.w) == 51 and s1.w[0] == 0.0 and s1.w[-1] == 1.0 and 0.5 in s1.w
    assert set(defs["sigma_sweep"].message_model) == {"inbox", "snapshot"}
    assert defs["sigma_sweep"].sigma_exp == (0.01, 0.02, 0.05, 0.1, 0.2, 0.5)
    assert defs["sparse_s2"].comm_range_m == (0.1,)
    assert all(s.endswith("_noisy") for s in defs["long_term_noisy"].scenario)
    assert defs["genomes_s2"].genome_runs >= 1
    for d in defs.values():
        assert d.seeds == 20 and d.duration_s == 60.0
    assert sum(d.n_runs for d in defs.values()) == 37760


def test_table2_sigma_resolves_per_algorithm():
    d = load_definition("w_sweep_s1")
    for cell in d.cells()[:: len(d.w)]:
        assert d.policy_kwargs(cell)["sigma_exp"] == DEFAULT_SIGMA_EXP[cell.algorithm]


def test_quick_variants_are_smaller():
    for d in builtin_definitions():
        q = d.quick_variant()
        assert q.n_runs < d.n_runs
        assert q.seeds < d.seeds and q.duration_s < d.duration_s and len(q.w) <= len(d.w)
        assert set(q.w) <= set(d.w)  # coarser w grid of the same sweep
        assert q.hash() != d.hash() and q.variant == "quick"


def test_hash_covers_results_fields_only():
    d = load_definition("sigma_sweep")
    assert d.with_seeds(3).hash() != d.hash()
    retitled = parse_definition({**_base(), "title": "a"}), parse_definition({**_base(), "title": "b"})
    assert retitled[0].hash() == retitled[1].hash()
    assert from_dict(d.to_dict()) == d and from_dict(d.to_dict()).hash() == d.hash()


def test_cells_are_the_product_in_order():
    d = parse_definition(_base(w=[0.1, 0.9], message_model=["inbox", "snapshot"],
                               algorithm=["baseline_ee", "affinity_ee"]))
    cells = d.cells()
    assert [c.index for c in cells] == list(range(8))
    assert len({c.cell_id for c in cells}) == 8
    assert (cells[0].algorithm, cells[0].w, cells[0].message_model) == ("baseline_ee", 0.1, "inbox")
    assert (cells[1].w, cells[1].message_model) == (0.1, "snapshot")


@pytest.mark.parametrize(("data", "words"), [
    (_base(w=[0.5, 1.5]), ["grid.w", "1.5"]),
    (_base(sigma_exp=[0.0]), ["sigma_exp", "0.0"]),
    (_base(sigma_exp=["tabel2"]), ["sigma_exp", "tabel2"]),
    (_base(algorithm=["nope"]), ["nope", "baseline_ee"]),
    (_base(scenario=["scenario9"]), ["scenario9"]),
    (_base(message_model=["radio"]), ["message_model", "radio"]),
    (_base(comm_range_m=[-1.0]), ["comm_range_m", "-1"]),
    (_base(noise_std=[-0.1]), ["noise_std", "-0.1"]),
    (_base(w=[0.5, 0.5]), ["repeated", "0.5"]),
    (_base(algorithm=["sb3:m.zip"], sigma_exp=[0.05]), ["sb3:m.zip", "sigma_exp"]),
    ({**_base(), "seeds": 0}, ["seeds", "0"]),
    ({**_base(), "duration_s": -2}, ["duration_s", "-2"]),
    ({**_base(), "colour": 1}, ["colour"]),
    ({**_base(), "world": {"dt_s": 5.0}}, ["dt_s", "5.0"]),
    ({**_base(), "world": {"duration_s": 5.0}}, ["duration_s"]),
    ({**_base(), "figures": {"f": "pie"}}, ["pie"]),
    ({**_base(), "record": {"genome_runs": 3}}, ["genome_runs", "3"]),
    ({"id": "t", "grid": {"scenario": ["scenario1"]}}, ["algorithm"]),
    ({**_base(), "id": "bad id"}, ["id", "bad id"]),
])
def test_bad_values_are_named(data, words):
    with pytest.raises(ValueError) as info:
        parse_definition(data)
    for word in words:
        assert word in str(info.value)


def test_load_by_id_or_file(write_definition):
    d = load_definition(write_definition())
    assert d.id == "tiny" and len(d.cells()) == 8
    with pytest.raises(ValueError, match="neither a shipped experiment id"):
        load_definition("no_such_experiment")
    with pytest.raises(ValueError, match="not valid TOML"):
        load_definition(write_definition("id = ", name="bad.toml"))


def test_reproduction_ids_come_from_the_shipped_files():
    """EXPERIMENT_IDS is read from defs/ (each file's ``reproduce`` position): SPEC section 7's
    seven, in order; a shipped file without the key (sigma_sweep_clip) is an extra only."""
    from benchmarks.experiments.definitions import EXPERIMENT_IDS, shipped_ids

    assert EXPERIMENT_IDS == ("sigma_sweep", "w_sweep_s1", "w_sweep_s2", "genomes_s2", "sparse_s2",
                              "long_term", "long_term_noisy")
    assert "sigma_sweep_clip" in shipped_ids() and "sigma_sweep_clip" not in EXPERIMENT_IDS


def test_reproduce_position_is_checked_and_not_hashed():
    import tomllib

    from benchmarks.experiments.definitions import parse_definition

    base = tomllib.loads('id = "x"\n[grid]\nscenario = ["scenario1"]\nalgorithm = ["static"]\n')
    assert parse_definition({**base, "reproduce": 3}).hash() == parse_definition(base).hash()
    with pytest.raises(ValueError, match="reproduce"):
        parse_definition({**base, "reproduce": 0})
