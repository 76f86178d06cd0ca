"""The ``swarm-ta`` dispatcher (swarm_ta_cli/cli.py): lazy parsers and what they import."""

from __future__ import annotations

import argparse
import importlib
import json
import subprocess
import sys

import pytest

from swarm_ta_cli.cli import COMMANDS, main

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

