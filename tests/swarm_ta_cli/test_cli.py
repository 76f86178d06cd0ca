"""The ``swarm-ta`` dispatcher (swarm_ta_cli/cli.py): lazy parsers and what they import."""

from __future__ import annotations

import argparse
import ast
import importlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

from swarm_ta_cli.cli import ALIASES, COMMANDS, main, parse

HEAVY = ("numba", "torch", "pandas", "scipy", "matplotlib", "stable_baselines3")


def _modules_after(code: str) -> set[str]:
    """Top-level package names in sys.modules after running ``code`` in a fresh interpreter."""
    probe = f"{code}\nimport json, sys\nprint(json.dumps(sorted({{m.split('.')[0] for m in sys.modules}})))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    return set(json.loads(out.stdout.strip().splitlines()[-1]))


def test_help_imports_no_heavy_package() -> None:
    """``swarm-ta --help``: neither numba nor torch (nor pandas, scipy, matplotlib)."""
    loaded = _modules_after("import contextlib, io\nfrom swarm_ta_cli.cli import main\n"
                            "with contextlib.redirect_stdout(io.StringIO()):\n    main([])\n"
                            "    with contextlib.suppress(SystemExit):\n        main(['--help'])")
    assert not loaded & set(HEAVY), loaded & set(HEAVY)
    assert not loaded & {"agents", "benchmarks"}  # no subcommand module was imported


def test_run_parser_imports_no_torch_or_plotting() -> None:
    """Building ``swarm-ta run``'s own parser loads the rule-based registry but not the RL or
    plotting stacks (they load in the handler, when --trajectory or sb3: asks for them); scipy
    is not checked: numba itself imports scipy.linalg when it starts."""
    loaded = _modules_after("from swarm_ta_cli.cli import build_parser\nbuild_parser('run')")
    assert "agents" in loaded
    assert not loaded & {"torch", "stable_baselines3", "matplotlib", "pandas"}


def test_help_lists_every_command(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    for name in COMMANDS:
        assert f"    {name}" in text


def test_unknown_command_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["no-such-command"])
    assert exc.value.code == 2
    assert "invalid choice: 'no-such-command'" in capsys.readouterr().err


@pytest.mark.parametrize("name", list(COMMANDS))
def test_summary_is_the_help_its_module_registers(name: str) -> None:
    """The one-line summary shown without importing a module equals the ``help=`` the module
    itself registers, so the two texts cannot drift apart."""
    module_name, func_name = COMMANDS[name].target.split(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        pytest.skip(f"optional package missing: {exc.name}")
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    getattr(module, func_name)(sub)
    helps = {a.dest: a.help for a in sub._choices_actions}
    assert helps == {name: COMMANDS[name].summary}



# ---------------------------------------------------------------------------- one place for the CLI
ROOT = Path(__file__).resolve().parents[2]
LIBRARY_PACKAGES = ("swarm_ta_env", "agents", "benchmarks")


def test_every_command_lives_in_swarm_ta_cli_commands_with_one_hook() -> None:
    """Each target is ``swarm_ta_cli.commands.<module>:register``, the module defines that hook,
    and every module of the folder is some command's (no orphan parser left behind)."""
    modules = set()
    for name, command in COMMANDS.items():
        module_name, func_name = command.target.split(":")
        assert module_name.startswith("swarm_ta_cli.commands."), (name, command.target)
        assert func_name == "register", (name, command.target)
        assert module_name.rpartition(".")[2] == name.replace("-", "_")
        path = ROOT / Path(*module_name.split(".")).with_suffix(".py")
        tree = ast.parse(path.read_text())
        hooks = [n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "register"]
        assert len(hooks) == 1 and [a.arg for a in hooks[0].args.args] == ["sub"], path
        modules.add(path.stem)
    on_disk = {p.stem for p in (ROOT / "swarm_ta_cli" / "commands").glob("*.py")} - {"__init__"}
    assert on_disk == modules


@pytest.mark.parametrize("name", list(COMMANDS))
def test_register_returns_its_parser_with_a_handler(name: str) -> None:
    module_name, _ = COMMANDS[name].target.split(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        pytest.skip(f"optional package missing: {exc.name}")
    sub = argparse.ArgumentParser(prog="swarm-ta").add_subparsers()
    parser = module.register(sub)
    assert parser is sub.choices[name]
    assert callable(parser.get_default("func"))


def _imports(path: Path, package: tuple[str, ...]) -> list[str]:
    """Every module name the file ``path`` (a module of ``package``) imports, anywhere in it;
    a relative import is resolved against ``package``."""
    names = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join([*package[: len(package) - node.level + 1], *([base] if base else [])])
            names += [base, *(f"{base}.{a.name}" for a in node.names)]
    return names


def _is_cli(name: str) -> bool:
    return name.split(".")[0] == "swarm_ta_cli" or "cli" in name.split(".")[1:]


def test_no_library_module_imports_the_command_line() -> None:
    """Nothing in swarm_ta_env/, agents/ or benchmarks/ imports swarm_ta_cli or a ``*.cli``
    module, at module level or inside a function; and no ``cli.py`` is left there."""
    offenders = []
    for top in LIBRARY_PACKAGES:
        for path in sorted((ROOT / top).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            package = parts if path.name == "__init__.py" else parts[:-1]
            offenders += [f"{path.relative_to(ROOT)}: {n}" for n in _imports(path, package) if _is_cli(n)]
    assert offenders == []
    assert [p for top in LIBRARY_PACKAGES for p in (ROOT / top).rglob("cli.py")] == []


def test_the_import_scan_sees_every_spelling(tmp_path: Path) -> None:
    """The scan above is not blind: a planted file's three ways of importing the CLI are found,
    and an import that merely contains the letters is not."""
    planted = tmp_path / "planted.py"
    planted.write_text("import agents.climate\n"
                       "def f():\n    from agents.learned import cli\n    import swarm_ta_cli.options\n"
                       "    from . import cli as c\n")
    names = _imports(planted, ("agents", "learned", "marl"))
    assert [n for n in names if _is_cli(n)] == ["agents.learned.cli", "swarm_ta_cli.options",
                                                "agents.learned.marl.cli"]


# ---------------------------------------------------------------------------- the old name of leaderboard
def test_benchmark_is_an_alias_of_leaderboard_with_a_note(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["--out", "lb", "--algorithm", "static", "--quick", "--workers", "1"]
    _, new = parse(["leaderboard", *argv])
    assert capsys.readouterr().err == ""
    _, old = parse(["benchmark", *argv])
    err = capsys.readouterr().err
    assert err == ("note: `swarm-ta benchmark` is now `swarm-ta leaderboard`; the old name goes in the "
                   "next release\n")
    assert old.func is new.func
    assert vars(old) == vars(new) and old.command == "leaderboard"


def test_help_lists_leaderboard_and_not_the_alias(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["--help"])
    commands = [line.split()[0] for line in capsys.readouterr().out.splitlines()
                if line.startswith("    ") and line.strip()]
    assert "leaderboard" in commands and "benchmark" not in commands
    assert set(ALIASES) == {"benchmark"} and ALIASES["benchmark"] in COMMANDS


def test_the_alias_runs_the_command(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """``swarm-ta benchmark`` with a bad option value fails exactly like ``leaderboard`` does."""
    rcs = [main([name, "--out", str(tmp_path / name), "--workers", "0"])
           for name in ("benchmark", "leaderboard")]
    err = capsys.readouterr().err.splitlines()
    assert rcs == [2, 2]
    assert err[0].startswith("note: `swarm-ta benchmark`")
    assert err[1:] == ["error: --workers must be an integer >= 1, got 0"] * 2


def test_rl_vs_ee_refuses_bad_sizes_before_running(capsys: pytest.CaptureFixture[str],
                                                   tmp_path: Path) -> None:
    pytest.importorskip("benchmarks.experiments.rl_vs_ee_marl")
    out = tmp_path / "rl"
    assert main(["rl-vs-ee", "--out", str(out), "--quick", "--seeds", "1", "--no-progress"]) == 2
    assert capsys.readouterr().err.strip() == "error: seeds must be an integer in [2, inf), got 1"
    assert main(["rl-vs-ee", "--out", str(out), "--workers", "0"]) == 2
    assert "workers must be an integer in [1, inf), got 0" in capsys.readouterr().err
    assert not out.exists()
