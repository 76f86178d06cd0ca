"""The old-against-new comparison (benchmarks/throughput/ab.py): the renaming that lets two
versions import side by side, the export of a revision, and a whole comparison. Never speed."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from benchmarks.throughput import ab

# the comparison reads revisions out of git: outside a git checkout (an unpacked sdist) there is
# nothing to compare with
needs_git = pytest.mark.skipif(not (ab.REPO / ".git").exists(), reason="not a git checkout")


def test_rename_imports_renames_the_packages_and_nothing_else() -> None:
    src = ("from swarm_ta_env.sim.engine import SwarmEngine\n"
           "import swarm_ta_env\n"
           "from agents.registry import make_policy\n"
           "from agents import loop\n"
           "import agents.learned.cli as cli\n"
           "spec = 'agents.learned.sb3:load'\n"
           '"""Steps the agents. Their swarm_ta_env_like names and my_agents stay."""\n'
           "n = len(env.agents.copy())\n")
    out = ab.rename_imports(src, "abc")
    assert out.splitlines() == [
        "from swarm_ta_env_abc.sim.engine import SwarmEngine",
        "import swarm_ta_env_abc",
        "from agents_abc.registry import make_policy",
        "from agents_abc import loop",
        "import agents_abc.learned.cli as cli",
        "spec = 'agents_abc.learned.sb3:load'",
        '"""Steps the agents. Their swarm_ta_env_like names and my_agents stay."""',
        "n = len(env.agents.copy())",  # an attribute named agents is not the package
    ]


@needs_git
def test_export_revision_copies_both_packages_renamed(tmp_path) -> None:
    root, suffix = ab.export_revision("HEAD", cache=tmp_path)
    head = subprocess.run(["git", "-C", str(ab.REPO), "rev-parse", "HEAD"], capture_output=True,
                          text=True, check=True).stdout.strip()
    assert suffix == head[:12] and root == tmp_path / suffix
    engine = (root / f"swarm_ta_env_{suffix}" / "sim" / "engine.py").read_text()
    assert f"from swarm_ta_env_{suffix}." in engine
    assert "from swarm_ta_env." not in engine and "import swarm_ta_env\n" not in engine
    assert (root / f"agents_{suffix}" / "registry.py").exists()
    # a second export reuses the copy (and the numba cache beside it)
    marker = root / f"swarm_ta_env_{suffix}" / "sim" / "engine.py"
    marker.write_text(engine + "# touched\n")
    assert ab.export_revision(head, cache=tmp_path) == (root, suffix)
    assert marker.read_text().endswith("# touched\n")


@needs_git
def test_an_unknown_revision_is_named_in_the_error(tmp_path) -> None:
    with pytest.raises(ValueError, match="no-such-rev"):
        ab.export_revision("no-such-rev", cache=tmp_path)


@needs_git
@pytest.mark.slow
def test_comparing_head_with_itself_ends_in_the_same_state(tmp_path, monkeypatch) -> None:
    # compiles the copy of HEAD once (about 30 s); the working tree of a clean clone is HEAD,
    # and even with local edits that change no result, both runs end in the same state
    monkeypatch.setattr(ab, "CACHE", tmp_path)
    res = ab.compare("HEAD", algorithm="biobjective_ee", n_robots=20, n_envs=2, ticks=30, runs=2)
    assert res["identical_state"]
    assert res["runs"] == 2 and res["ratio_new_old"] > 0
    lo, hi = res["ratio_spread"]
    assert lo <= res["ratio_new_old"] <= hi


def test_state_differences_compares_by_name_and_skips_scratch() -> None:
    # hand-built states: the new version gained a field before "metrics" (so a comparison by
    # position would pair "metrics" with "cell_x"), and the scratch differs, as it does between
    # the serial and the parallel path of one run
    old = {"robots": np.arange(6.0), "buf": np.zeros(3, np.int32), "metrics": np.array([1.0, np.nan])}
    new = {"robots": np.arange(6.0), "buf": np.ones(3, np.int32), "cell_x": np.zeros(2),
           "metrics": np.array([1.0, np.nan])}
    assert ab.state_differences(old, new) == {"differ": [], "only_old": [], "only_new": ["cell_x"]}
    # one changed bit, or a changed shape, is a difference and is named
    bumped = dict(new, robots=np.nextafter(np.arange(6.0), 7.0))
    assert ab.state_differences(old, bumped)["differ"] == ["robots"]
    reshaped = dict(new, metrics=np.array([1.0, np.nan, 0.0]))
    assert ab.state_differences(old, reshaped)["differ"] == ["metrics"]
    assert ab.state_differences(new, old)["only_old"] == ["cell_x"]
