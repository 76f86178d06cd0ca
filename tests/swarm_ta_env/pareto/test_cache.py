"""The front cache (swarm_ta_env/pareto/cache.py): keys, memo, disk, atomic writes."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import numpy as np
import pytest

from swarm_ta_env.pareto import cache, exact, method_settings, pareto_front
from swarm_ta_env.scenarios import Scenario, make_scenario


@pytest.fixture()
def fresh_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path))
    cache.clear_memo()
    yield tmp_path
    cache.clear_memo()


def _counting(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    calls: list[int] = []
    real = exact.exact_front

    def counted(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(exact, "exact_front", counted)
    return calls


def _refuse(*_args, **_kwargs):
    raise AssertionError("the front was recomputed instead of read from the cache")


def test_second_call_reads_memo_then_disk(fresh_cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    calls = _counting(monkeypatch)
    first = pareto_front("scenario2", grid=100)
    assert len(calls) == 1
    files = list(fresh_cache.glob("front-*.npz"))
    assert len(files) == 1
    monkeypatch.setattr(exact, "exact_front", _refuse)
    assert pareto_front("scenario2", grid=100) is first  # in-process memo
    cache.clear_memo()
    again = pareto_front("scenario2", grid=100)  # from disk
    np.testing.assert_array_equal(again.points, first.points)
    np.testing.assert_array_equal(again.genomes, first.genomes)
    assert again.error_bound == first.error_bound
    assert (again.method, again.n_robots, again.settings, again.scenario) == \
        (first.method, first.n_robots, first.settings, first.scenario)


def test_key_depends_on_everything_the_front_depends_on() -> None:
    s1, s2 = make_scenario("scenario1"), make_scenario("scenario2")
    ex = method_settings("exact")
    base = cache.front_key(s1, 20, "exact", ex)
    assert base == cache.front_key(make_scenario("scenario1"), 20, "exact", dict(ex))  # stable
    assert base == cache.front_key(make_scenario("scenario1_noisy"), 20, "exact", ex)  # noise-free
    others = {
        cache.front_key(s2, 20, "exact", ex),
        cache.front_key(s1, 19, "exact", ex),
        cache.front_key(s1, 20, "exact", method_settings("exact", grid=999)),
        cache.front_key(s1, 20, "nsga2", method_settings("nsga2")),
        cache.front_key(s1, 20, "nsga2", method_settings("nsga2", seed=1)),
        cache.front_key(Scenario("mine", f=s1.f, g=lambda m: 1 - m), 20, "exact", ex),
    }
    assert base not in others and len(others) == 6


def test_key_includes_format_version(monkeypatch: pytest.MonkeyPatch) -> None:
    s1 = make_scenario("scenario1")
    before = cache.front_key(s1, 20, "exact", {"grid": 10})
    monkeypatch.setattr(cache, "FORMAT_VERSION", cache.FORMAT_VERSION + 1)
    assert cache.front_key(s1, 20, "exact", {"grid": 10}) != before


def test_failed_write_leaves_no_file(fresh_cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    front = exact.exact_front(make_scenario("scenario1"), 3, 10)
    path = fresh_cache / "front-x.npz"

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk full"):
        cache.save_front(path, front, "k")
    assert list(fresh_cache.iterdir()) == []  # neither the target nor a temporary file


def test_corrupt_or_foreign_file_is_recomputed(fresh_cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    calls = _counting(monkeypatch)
    scen = make_scenario("scenario1")
    key = cache.front_key(scen, 20, "exact", {"grid": 50})
    cache.cache_path(key).parent.mkdir(parents=True, exist_ok=True)
    cache.cache_path(key).write_bytes(b"half a file")
    pareto_front(scen, grid=50)
    assert len(calls) == 1
    assert cache.load_front(cache.cache_path(key), key) is not None  # rewritten, whole
    assert cache.load_front(cache.cache_path(key), "another key") is None


def test_concurrent_writers_never_expose_half_files(fresh_cache: Path) -> None:
    front = exact.exact_front(make_scenario("scenario2"), 20, 300)
    path = fresh_cache / "front-shared.npz"
    stop = threading.Event()
    bad: list[str] = []

    def writer() -> None:
        while not stop.is_set():
            cache.save_front(path, front, "k")

    def reader() -> None:
        for _ in range(200):
            if path.exists():
                got = cache.load_front(path, "k")
                if got is None or not np.array_equal(got.local, front.local):
                    bad.append("partial")
    writers = [threading.Thread(target=writer) for _ in range(2)]
    for t in writers:
        t.start()
    reader()
    stop.set()
    for t in writers:
        t.join()
    assert not bad
    assert [p.name for p in fresh_cache.iterdir()] == ["front-shared.npz"]


def test_default_directory(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(cache.ENV_VAR, raising=False)
    assert cache.cache_dir() == Path.home() / ".cache" / "swarm-ta-env" / "pareto"
