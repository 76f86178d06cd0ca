"""User policies as plug-ins (agents/plugins.py, agents/registry.make_policy, ``swarm-ta run`` /
``animate``): a factory in a temporary module (the ``user_plugin`` fixture of tests/conftest.py)
runs exactly like the built-in policy it wraps; every failure is a one-line error, exit 2;
names registered in the ``swarm_ta.policies`` entry-point group of an installed distribution
resolve."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from agents.loop import run_episodes
from agents.plugins import ENTRY_POINT_GROUP, entry_point_specs, is_plugin_name, is_plugin_spec
from agents.registry import make_policy
from agents.rule_based import RuleBasedPolicy
from swarm_ta_cli.cli import main
from swarm_ta_env.config import WorldConfig

pytestmark = pytest.mark.usefixtures("one_numba_thread")
SHORT = WorldConfig(duration_s=2.0)
CELL = ["--scenario", "scenario2", "--w", "0.5", "--duration", "2"]


def invoke(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    """Exit status, stdout and stderr of ``swarm-ta argv...``."""
    try:
        rc = main(list(argv))
    except SystemExit as exc:
        rc = exc.code
    out, err = capsys.readouterr()
    return int(rc or 0), out, err


def assert_same_metrics(a, b) -> None:
    assert a.seeds == b.seeds
    assert set(a.metrics) == set(b.metrics)
    for k in a.metrics:
        np.testing.assert_array_equal(a.metrics[k], b.metrics[k], err_msg=k)


def fake_distribution(root: Path, dist: str, entries: dict[str, str]) -> Path:
    """An installed distribution as importlib.metadata finds it: a ``.dist-info`` folder with
    METADATA and entry_points.txt in ``root`` (put ``root`` on sys.path)."""
    info = root / f"{dist}-1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 1.0\n")
    lines = [f"[{ENTRY_POINT_GROUP}]", *(f"{k} = {v}" for k, v in entries.items())]
    (info / "entry_points.txt").write_text("\n".join(lines) + "\n")
    return root


# ---------------------------------------------------------------------------- same as built-in
@pytest.mark.parametrize("factory, builtin", [
    ("wrapped_biobjective", "biobjective_ee"),    # returns the built-in: fused path
    ("Builders.irw", "individual_random_walk"),  # a dotted attribute
    ("Delegating", "biobjective_ee"),            # its own Policy class: engine path
])
def test_plugin_runs_exactly_like_the_builtin_it_wraps(user_plugin, factory, builtin):
    seeds = [3, 4, 5, 6]
    mine = run_episodes(f"{user_plugin}:{factory}", "scenario2", 0.5, seeds, SHORT)
    ref = run_episodes(builtin, "scenario2", 0.5, seeds, SHORT)
    assert_same_metrics(mine, ref)


def test_make_policy_forwards_keyword_arguments_to_the_factory(user_plugin):
    p = make_policy(f"{user_plugin}:with_sigma", sigma_exp=0.125)
    assert isinstance(p, RuleBasedPolicy) and (p.name, p.sigma_exp) == ("baseline_ee", 0.125)


def test_cli_run_of_a_plugin_equals_the_builtin_and_records_the_algorithm_string(user_plugin, capsys):
    import json

    spec = f"{user_plugin}:wrapped_biobjective"
    rc, out, _ = invoke(capsys, "run", "--algorithm", spec, *CELL, "--seeds", "3", "--json")
    assert rc == 0
    mine = json.loads(out)
    rc, out, _ = invoke(capsys, "run", "--algorithm", "biobjective_ee", *CELL, "--seeds", "3", "--json")
    ref = json.loads(out)
    assert mine["runs"] == ref["runs"]
    assert mine["config"]["algorithm"] == spec
    assert mine["config"]["policy_name"] == "biobjective_ee"


def test_cli_animate_of_a_plugin_draws_the_same_frames(user_plugin, capsys, tmp_path):
    args = [*CELL, "--duration", "0.5", "--every", "10", "--seed", "2"]
    rc1, _, _ = invoke(capsys, "animate", "--algorithm", f"{user_plugin}:Delegating", *args,
                       "--out", str(tmp_path / "mine.gif"))
    rc2, _, _ = invoke(capsys, "animate", "--algorithm", "biobjective_ee", *args,
                       "--out", str(tmp_path / "ref.gif"))
    assert (rc1, rc2) == (0, 0)
    assert (tmp_path / "mine.gif").read_bytes() == (tmp_path / "ref.gif").read_bytes()


# ---------------------------------------------------------------------------- errors
ERRORS = [  # (algorithm, the tokens the one-line message must hold)
    ("no_such_module_xyz:make", ["'no_such_module_xyz'", "no module named"]),
    ("no_such_pkg_xyz.sub:make", ["'no_such_pkg_xyz'", "no module named"]),
    ("{mod}:missing_factory", ["module '{mod}'", "'missing_factory'", "no attribute"]),
    ("{mod}:Builders.missing", ["'{mod}:Builders'", "'missing'", "no attribute"]),
    ("{mod}:not_a_policy", ["{mod}:not_a_policy", "returned builtins.str", "not an agents.base.Policy"]),
    ("{mod}:NOT_CALLABLE", ["'NOT_CALLABLE'", "not callable"]),
    ("{mod}:raises", ["{mod}:raises", "RuntimeError", "factory exploded"]),
    ("not_registered_anywhere", ["'not_registered_anywhere'", "unknown algorithm"]),
]


@pytest.mark.parametrize("algorithm, tokens", ERRORS, ids=[e[0] for e in ERRORS])
@pytest.mark.parametrize("command", ["run", "animate"])
def test_bad_plugin_exits_2_with_one_line_naming_it(user_plugin, capsys, tmp_path, command,
                                                    algorithm, tokens):
    algorithm = algorithm.format(mod=user_plugin)
    out_opt = ["--out", str(tmp_path / "x.gif")] if command == "animate" else ["--seeds", "1"]
    rc, out, err = invoke(capsys, command, "--algorithm", algorithm, *CELL, *out_opt)
    assert rc == 2
    assert out == "" and "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    for t in tokens:
        assert t.format(mod=user_plugin) in lines[0], (t, lines[0])
    assert list(tmp_path.iterdir()) == []


def test_a_missing_dependency_of_the_plugin_module_is_named(tmp_path, monkeypatch, capsys):
    (tmp_path / "plugin_needing_dep.py").write_text("import not_installed_dep_xyz\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    rc, _, err = invoke(capsys, "run", "--algorithm", "plugin_needing_dep:make", *CELL)
    assert rc == 2
    assert "'plugin_needing_dep'" in err and "missing module 'not_installed_dep_xyz'" in err


def test_sigma_exp_is_refused_for_a_plugin(user_plugin, capsys):
    rc, _, err = invoke(capsys, "run", "--algorithm", f"{user_plugin}:with_sigma", *CELL,
                        "--sigma-exp", "0.1")
    assert rc == 2 and "--sigma-exp" in err


@pytest.mark.parametrize("name, expected", [
    ("pkg.mod:factory", True), ("pkg:Cls.build", True), ("sb3:model.zip", False),
    ("biobjective_ee", False), ("pkg.mod:", False), (":factory", False), ("a b:c", False),
    ("pkg/mod:factory", False), (3, False)])
def test_spec_syntax(name, expected):
    assert is_plugin_spec(name) is expected


# ---------------------------------------------------------------------------- entry points
def test_entry_point_of_an_installed_distribution_resolves(user_plugin, tmp_path, monkeypatch, capsys):
    import json

    fake_distribution(tmp_path, "swarm_fake_policies",
                      {"fake_biobjective": f"{user_plugin}:wrapped_biobjective"})
    monkeypatch.syspath_prepend(str(tmp_path))
    assert entry_point_specs()["fake_biobjective"] == f"{user_plugin}:wrapped_biobjective"
    assert is_plugin_name("fake_biobjective")
    assert_same_metrics(run_episodes("fake_biobjective", "scenario2", 0.5, 3, SHORT),
                        run_episodes("biobjective_ee", "scenario2", 0.5, 3, SHORT))
    rc, out, _ = invoke(capsys, "run", "--algorithm", "fake_biobjective", *CELL, "--seeds", "2", "--json")
    assert rc == 0 and json.loads(out)["config"]["algorithm"] == "fake_biobjective"


def test_entry_point_to_a_missing_factory_names_both(user_plugin, tmp_path, monkeypatch):
    fake_distribution(tmp_path, "swarm_fake_broken", {"broken": f"{user_plugin}:gone"})
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ValueError, match=rf"'broken' \(entry point swarm_ta.policies:broken = "
                                         rf"'{user_plugin}:gone'\).*no attribute 'gone'"):
        make_policy("broken")


def test_one_name_registered_twice_is_ambiguous(user_plugin, tmp_path, monkeypatch):
    fake_distribution(tmp_path / "a", "swarm_fake_a", {"twice": f"{user_plugin}:wrapped_biobjective"})
    fake_distribution(tmp_path / "b", "swarm_fake_b", {"twice": f"{user_plugin}:Builders.irw"})
    monkeypatch.syspath_prepend(str(tmp_path / "a"))
    monkeypatch.syspath_prepend(str(tmp_path / "b"))
    with pytest.raises(ValueError, match="registers it several times"):
        make_policy("twice")


def test_builtin_names_win_over_an_entry_point(user_plugin, tmp_path, monkeypatch):
    fake_distribution(tmp_path, "swarm_fake_shadow", {"biobjective_ee": f"{user_plugin}:not_a_policy"})
    monkeypatch.syspath_prepend(str(tmp_path))
    p = make_policy("biobjective_ee")
    assert isinstance(p, RuleBasedPolicy) and p.name == "biobjective_ee"


def test_plugin_importing_the_registry_loads_in_a_fresh_interpreter(user_plugin):
    """No import cycle, whichever of the plug-in loader, the registry or the plug-in comes first."""
    import importlib.util

    folder = str(Path(importlib.util.find_spec(user_plugin).origin).parent)
    code = (f"import agents.plugins, {user_plugin}\n"
            "from agents.registry import make_policy\n"
            f"print(make_policy('{user_plugin}:wrapped_biobjective').name)\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([folder, os.getcwd(),
                                                        os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "biobjective_ee"
