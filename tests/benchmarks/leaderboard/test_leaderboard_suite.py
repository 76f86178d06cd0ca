"""Task suites as data (benchmarks/leaderboard/suite.py, suites/suite_v0.toml): the shipped
suite holds exactly the tasks issue 10 lists, and every malformed entry is a clear error."""

from __future__ import annotations

import pytest

from benchmarks.leaderboard.suite import load_suite, parse_suite, shipped_suites

GOOD = {
    "suite": "mini", "version": 1, "w": [0.2, 0.8], "seeds": 3, "duration_s": 2.0,
    "quick": {"seeds": 2, "duration_s": 1.0},
    "environment": [{"id": "s1", "scenario": "scenario1"},
                    {"id": "s2_sparse", "scenario": "scenario2", "comm_range_m": 0.1}],
}


def test_suite_v0_is_the_issue_10_task_list():
    s = load_suite("suite_v0")
    assert "suite_v0" in shipped_suites()
    assert (s.name, s.version, s.w) == ("suite_v0", 0, (0.2, 0.5, 0.8))
    base = ["scenario1", "scenario2", "scenario3_1", "scenario3_2", "scenario3_3"]
    expected = {(n, 0.5) for n in base} | {(n + "_noisy", 0.5) for n in base} | {("scenario2", 0.1)}
    got = [(e.scenario, e.comm_range_m) for e in s.environments]
    assert len(got) == 11 and set(got) == expected
    assert len(s.tasks()) == 33 and len({t.task_id for t in s.tasks()}) == 33
    assert (s.seeds, s.duration_s, s.quick_seeds, s.quick_duration_s) == (20, 60.0, 5, 20.0)


def test_definitions_cover_every_task_once_with_the_same_seeds():
    s = load_suite("suite_v0")
    defs = s.definitions("baseline_ee")
    assert [g for g, _ in defs] == ["comm0p5", "comm0p1"]
    seen = []
    for _, d in defs:
        assert d.seed_list == list(range(20)) and d.duration_s == 60.0 and d.algorithm == ("baseline_ee",)
        for c in d.cells():
            seen.append(s.task_of(c.scenario, c.comm_range_m, c.w).task_id)
    assert sorted(seen) == sorted(t.task_id for t in s.tasks())
    quick = s.definitions("baseline_ee", quick=True)
    assert all(d.seeds == 5 and d.duration_s == 20.0 and d.variant == "quick" for _, d in quick)
    assert all(d.seeds == 7 for _, d in s.definitions("baseline_ee", quick=True, seeds=7))
    # definitions differ by algorithm (they key separate results folders), not by title
    assert defs[0][1].hash() != s.definitions("affinity_ee")[0][1].hash()


def _with(path: str, value):
    """GOOD with one entry replaced (``"environment.1.id"`` style paths; None deletes)."""
    import copy

    data = copy.deepcopy(GOOD)
    keys = path.split(".")
    target = data
    for k in keys[:-1]:
        target = target[int(k)] if isinstance(target, list) else target[k]
    last = int(keys[-1]) if isinstance(target, list) else keys[-1]
    if value is None:
        del target[last]
    else:
        target[last] = value
    return data


BAD = [  # (path, value, tokens in the message)
    ("colour", "red", ["unknown keys", "colour"]),
    ("w", None, ["missing key 'w'"]),
    ("version", None, ["missing key 'version'"]),
    ("environment", None, ["missing key 'environment'"]),
    ("suite", "bad name", ["suite must match", "'bad name'"]),
    ("version", -1, ["version", "-1"]),
    ("version", "0", ["version", "'0'"]),
    ("w", [], ["w must be a non-empty list"]),
    ("w", [0.2, 1.5], ["w must be a number in [0, 1]", "1.5"]),
    ("w", [0.2, 0.2], ["repeated", "0.2"]),
    ("seeds", 0, ["seeds", "0"]),
    ("duration_s", 0.0, ["duration_s", "(0, inf)"]),
    ("quick", {"seeds": 2, "w_step": 0.1}, ["[quick]", "w_step"]),
    ("quick.seeds", 1.5, ["quick.seeds", "integer", "1.5"]),
    ("environment", [], ["at least one environment"]),
    ("environment.0.scenario", "scenario9", ["environment 1", "unknown scenario 'scenario9'"]),
    ("environment.0.id", "s 1", ["environment 1", "id must match", "'s 1'"]),
    ("environment.0.noise", 0.1, ["environment 1", "unknown keys", "noise"]),
    ("environment.1.comm_range_m", -0.1, ["environment 2", "comm_range_m", "-0.1"]),
    ("environment.1.id", "s1", ["environment 2", "'s1' is used twice"]),
    ("environment.1.scenario", None, ["environment 2", "missing key 'scenario'"]),
]


@pytest.mark.parametrize("path, value, tokens", BAD, ids=[f"{b[0]}={b[1]}" for b in BAD])
def test_bad_entries_give_clear_errors(path, value, tokens):
    with pytest.raises(ValueError) as info:
        parse_suite(_with(path, value), "mini.toml")
    message = str(info.value)
    assert message.startswith("mini.toml: ") and "\n" not in message
    for t in tokens:
        assert t in message, (t, message)


def test_the_same_task_twice_is_refused():
    data = _with("environment.1", {"id": "again", "scenario": "scenario1", "comm_range_m": 0.5})
    with pytest.raises(ValueError, match="'again' is the same task as 's1'"):
        parse_suite(data, "mini.toml")


def test_files_load_and_bad_files_are_named(tmp_path):
    good = parse_suite(GOOD, "x")
    assert [t.task_id for t in good.tasks()] == ["s1/w=0.2", "s1/w=0.8", "s2_sparse/w=0.2",
                                                 "s2_sparse/w=0.8"]
    bad = tmp_path / "broken.toml"
    bad.write_text("suite = \n")
    with pytest.raises(ValueError, match=r"broken\.toml: not valid TOML"):
        load_suite(bad)
    with pytest.raises(ValueError, match="neither a shipped suite"):
        load_suite(tmp_path / "absent.toml")

