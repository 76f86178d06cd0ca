"""Plug-in policies in experiment TOML files (definitions.py, runner.py): the algorithm string
keys the cells and the ``algorithm`` column, worker processes and Dask workers import the
plug-in by name, and the rows equal those of the built-in policy it wraps."""

from __future__ import annotations

import pandas as pd
import pytest

from benchmarks.experiments.definitions import load_definition
from benchmarks.experiments.runner import run_experiment, run_in_memory
from benchmarks.experiments.store import read_results
from swarm_ta_cli.cli import main

PLUGIN_DEF = """
id = "plugin"
seeds = 3
duration_s = 2.0

[grid]
scenario = ["scenario2"]
algorithm = ["{algorithm}"]
w = [0.2, 0.8]
"""
METRIC_COLUMNS = ["peak_local", "peak_global", "peak_total", "mean_total", "final_xbar"]


def _metrics(df: pd.DataFrame) -> pd.DataFrame:
    return df[["cell_index", "seed", "w", *METRIC_COLUMNS]].reset_index(drop=True)


def test_plugin_cells_equal_the_builtin_ones_and_keep_the_algorithm_string(user_plugin, write_definition):
    spec = f"{user_plugin}:wrapped_biobjective"
    d = load_definition(write_definition(PLUGIN_DEF.format(algorithm=spec)))
    assert [c.algorithm for c in d.cells()] == [spec, spec]
    assert d.policy_kwargs(d.cells()[0]) == {}  # a plug-in is built with no options
    mine = run_in_memory(d)
    ref = run_in_memory(load_definition(write_definition(PLUGIN_DEF.format(algorithm="biobjective_ee"),
                                                         "ref.toml")))
    pd.testing.assert_frame_equal(_metrics(mine), _metrics(ref))
    assert set(mine["algorithm"]) == {spec} and set(mine["policy_name"]) == {"biobjective_ee"}
    assert spec in d.cells()[0].cell_id


def test_plugin_with_sigma_exp_is_refused(user_plugin, write_definition):
    text = PLUGIN_DEF.format(algorithm=f"{user_plugin}:wrapped_biobjective") + "sigma_exp = [0.05]\n"
    with pytest.raises(ValueError, match="takes no sigma_exp"):
        load_definition(write_definition(text))


def test_unknown_name_lists_the_plugin_forms(write_definition):
    with pytest.raises(ValueError, match=r"unknown algorithm 'nope'.*package\.module:factory"):
        load_definition(write_definition(PLUGIN_DEF.format(algorithm="nope")))


def test_experiment_with_a_missing_factory_exits_2_naming_it(user_plugin, write_definition, tmp_path,
                                                             capsys):
    path = write_definition(PLUGIN_DEF.format(algorithm=f"{user_plugin}:gone"))
    rc = main(["experiment", str(path), "--out", str(tmp_path / "out"), "--workers", "1",
               "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2
    last = err.strip().splitlines()[-1]
    assert last.startswith("error: ") and f"module '{user_plugin}' has no attribute 'gone'" in last


@pytest.mark.slow
def test_worker_processes_and_dask_import_the_plugin_by_name(user_plugin, write_definition, tmp_path):
    """~15 s: a 2-process pool and a 2-process Dask LocalCluster, each importing the plug-in
    module from the temporary folder on the parent's sys.path."""
    from dask.distributed import LocalCluster

    spec = f"{user_plugin}:Delegating"
    d = load_definition(write_definition(PLUGIN_DEF.format(algorithm=spec)))
    ref = run_in_memory(d)
    run_experiment(d, tmp_path / "pool", workers=2, cells_per_task=1, progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        run_experiment(d, tmp_path / "dask", scheduler=cluster.scheduler_address, cells_per_task=1,
                       progress=False)
    for folder in ("pool", "dask"):
        _, table = read_results(tmp_path / folder)
        pd.testing.assert_frame_equal(_metrics(table), _metrics(ref))
        assert set(table["algorithm"]) == {spec}
