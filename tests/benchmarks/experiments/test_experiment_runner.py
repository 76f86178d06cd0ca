"""Running a definition into a results folder: rows, resume, refusal, placement-independence."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from agents.loop import run_episodes
from benchmarks.experiments.definitions import load_definition
from benchmarks.experiments.runner import plan_tasks, run_experiment, run_in_memory
from benchmarks.experiments.store import ResultsStore, canonical, read_genomes, read_results
from swarm_ta_cli.cli import main


def test_rows_are_run_episodes_rows(write_definition, tmp_path):
    d = load_definition(write_definition())
    run_experiment(d, tmp_path / "out", workers=1, progress=False)
    _, df = read_results(tmp_path / "out")
    assert len(df) == 8 * 2 and not df.duplicated(["cell_index", "seed"]).any()
    assert (df["definition_hash"] == d.hash()).all()
    # one cell recomputed directly: same numbers, and the config fields are columns
    cell = d.cells()[5]
    ref = run_episodes(cell.algorithm, cell.scenario, cell.w, d.seed_list, d.world_config(cell),
                       policy_kwargs=d.policy_kwargs(cell), optimality_gap=False)
    rows = df[df["cell_index"] == 5]
    for k in ("peak_local", "peak_global", "mean_total", "convergence_time"):
        np.testing.assert_array_equal(rows[k].to_numpy(), ref.metrics[k])
    assert (rows["message_model"] == cell.message_model).all() and (rows["w"] == cell.w).all()
    assert (rows["sigma_exp"] == 0.02).all() and (rows["cell_id"] == cell.cell_id).all()


def test_resume_runs_only_missing_cells(write_definition, tmp_path):
    d = load_definition(write_definition())
    full = run_in_memory(d)
    out = tmp_path / "out"
    cells = d.cells()
    with ResultsStore(out, d) as store:  # an interrupted session: 3 of 8 cells stored
        from benchmarks.experiments.runner import run_cell
        store.write_part(pd.concat([run_cell(d, cells[i])[0] for i in (0, 1, 5)]), {})
    summary = run_experiment(d, out, workers=1, progress=False, cells_per_task=2)
    assert summary.cells_skipped == 3 and summary.cells_run == 5
    _, df = read_results(out)
    pd.testing.assert_frame_equal(canonical(df), full)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["complete"] and manifest["cells_done"] == 8
    again = run_experiment(d, out, workers=1, progress=False)  # nothing left to do
    assert again.cells_run == 0 and again.cells_skipped == 8


def test_mismatched_folder_is_refused(write_definition, tmp_path, capsys):
    path = write_definition()
    d = load_definition(path)
    out = tmp_path / "out"
    run_experiment(d, out, workers=1, progress=False)
    other = d.with_seeds(3)
    with pytest.raises(ValueError) as info:
        run_experiment(other, out, workers=1, progress=False)
    assert d.hash() in str(info.value) and other.hash() in str(info.value)
    before = sorted(p.name for p in (out / "parts").iterdir())
    code = main(["experiment", str(path), "--out", str(out), "--seeds", "3", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and d.hash() in err and other.hash() in err
    assert sorted(p.name for p in (out / "parts").iterdir()) == before  # nothing was mixed in


def test_genome_trajectories_are_stored(write_definition, tmp_path):
    text = write_definition().read_text() + "\n[record]\ngenome_runs = 1\n"
    d = load_definition(write_definition(text, "g.toml"))
    run_experiment(d, tmp_path / "out", workers=1, progress=False)
    genomes = read_genomes(tmp_path / "out")
    assert sorted(genomes) == list(range(8))
    cell = d.cells()[3]
    ref = run_episodes(cell.algorithm, cell.scenario, cell.w, [0], d.world_config(cell),
                       policy_kwargs=d.policy_kwargs(cell), record_genomes=True, optimality_gap=False)
    g = genomes[3]
    assert g["genomes"].shape == (1, d.world_config(cell).n_ticks + 1, 20)
    np.testing.assert_allclose(g["genomes"][0], ref.genomes[0], atol=1e-6)  # stored as float32
    np.testing.assert_allclose(g["xbar"][0], ref.genomes[0].mean(axis=1), atol=1e-6)
    _, df = read_results(tmp_path / "out")
    final = df[(df["cell_index"] == 3) & (df["seed"] == 0)]["final_xbar"].iloc[0]
    assert abs(g["genomes"][0, -1].mean() - final) < 1e-6


def test_tasks_cover_remaining_cells_once(write_definition):
    d = load_definition(write_definition())
    remaining = [0, 2, 3, 4, 7]
    for workers in (1, 2, 8):
        tasks = plan_tasks(d, remaining, workers)
        assert sorted(i for t in tasks for i in t) == remaining
    assert [len(t) for t in plan_tasks(d, remaining, 1, cells_per_task=2)] == [2, 2, 1]


@pytest.mark.slow
def test_local_workers_and_dask_give_identical_tables(write_definition, tmp_path):
    """~15 s: spawns a 2-process pool and a 2-process Dask LocalCluster."""
    from dask.distributed import LocalCluster

    d = load_definition(write_definition())
    run_experiment(d, tmp_path / "w1", workers=1, progress=False)
    run_experiment(d, tmp_path / "w2", workers=2, progress=False, cells_per_task=1)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        run_experiment(d, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False,
                       cells_per_task=3)
    tables = [read_results(tmp_path / k)[1] for k in ("w1", "w2", "dask")]
    assert len(tables[0]) == 16
    for t in tables[1:]:
        pd.testing.assert_frame_equal(canonical(t), canonical(tables[0]))
