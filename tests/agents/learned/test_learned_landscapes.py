"""The random landscape family of regime (b) training (agents/learned/landscapes.py)."""

from __future__ import annotations

import numpy as np
import pytest

from agents.learned.landscapes import LandscapeFamily, pad_table, scenario_from_tables
from swarm_ta_env.scenarios import mixture_value


def test_draws_stay_inside_the_documented_family() -> None:
    fam = LandscapeFamily()
    rng = np.random.default_rng(0)
    counts = set()
    for _ in range(300):
        ftab, gtab, w = fam.sample(rng)
        assert ftab.shape == (3, 3) and gtab.shape == (1, 3) and 0.0 <= w <= 1.0
        live = ftab[ftab[:, 2] != 0.0]
        counts.add(len(live))
        for tab in (live, gtab):
            assert np.all((tab[:, 0] >= 0) & (tab[:, 0] <= 1))
            assert np.all((tab[:, 1] >= 0.1) & (tab[:, 1] <= 0.3))
            assert np.all((tab[:, 2] >= 0.5) & (tab[:, 2] <= 1.0))
        assert np.all(ftab[len(live):] == (0.0, 1.0, 0.0))  # padding adds nothing
    assert counts == {1, 2, 3}


def test_scenario_from_tables_evaluates_like_the_table() -> None:
    ftab, gtab, _ = LandscapeFamily().sample(np.random.default_rng(3))
    scen = scenario_from_tables(ftab, gtab)
    xs = np.linspace(0, 1, 11)
    np.testing.assert_allclose(scen.f(xs), [mixture_value(ftab, x) for x in xs], rtol=1e-12)
    np.testing.assert_allclose(scen.g(xs), [mixture_value(gtab, x) for x in xs], rtol=1e-12)
    assert pad_table(gtab, 2).shape == (2, 3)
    with pytest.raises(ValueError, match="more than"):
        pad_table(ftab, 2)


@pytest.mark.parametrize("bad, match", [({"width": (0.0, 0.3)}, "width min"),
                                        ({"w": (0.2, 1.5)}, "w max"),
                                        ({"f_bumps": (2, 1)}, "f_bumps max"),
                                        ({"noise_std": -0.1}, "noise_std")])
def test_bad_family_is_rejected(bad: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        LandscapeFamily(**bad)
