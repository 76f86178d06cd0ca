"""The bench's huge-page settings: PyTorch's allocator variable set only where the caller did
not set it, and the kernel's mode read from its sysfs line."""

from __future__ import annotations

import os

import pytest

from benchmarks.throughput.harness import TORCH_HUGE_PAGES, thp_mode, torch_huge_pages
from benchmarks.throughput.table import machine_line


def test_sets_the_variable_when_unset(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(TORCH_HUGE_PAGES, raising=False)
    assert torch_huge_pages() == "1"
    assert os.environ[TORCH_HUGE_PAGES] == "1"


def test_keeps_the_callers_value(monkeypatch: pytest.MonkeyPatch) -> None:
    # THP_MEM_ALLOC_ENABLE=0 swarm-ta bench must measure torch's default allocator
    monkeypatch.setenv(TORCH_HUGE_PAGES, "0")
    assert torch_huge_pages() == "0"
    assert os.environ[TORCH_HUGE_PAGES] == "0"


@pytest.mark.parametrize(("text", "mode"), [("always [madvise] never\n", "madvise"),
                                            ("[always] madvise never\n", "always"),
                                            ("always madvise [never]\n", "never"),
                                            ("garbled\n", None)])
def test_thp_mode_reads_the_bracketed_word(tmp_path, text: str, mode: str | None) -> None:
    f = tmp_path / "enabled"
    f.write_text(text)
    assert thp_mode(str(f)) == mode


def test_thp_mode_without_the_file(tmp_path) -> None:
    assert thp_mode(str(tmp_path / "missing")) is None


def test_machine_line_names_both_settings() -> None:
    mach = {"cores": 2, "processor": "x", "numba": "0", "numba_threads": 2,
            "numba_threading_layer": "omp", "numpy": "2", "pettingzoo": "1", "python": "3.11",
            "load_avg_before": [0.5], "load_avg_1_5_15": [0.7], "thp_mode": "madvise",
            "torch_thp_alloc": "1"}
    assert "huge pages: kernel madvise, torch THP_MEM_ALLOC_ENABLE=1" in machine_line(mach)
