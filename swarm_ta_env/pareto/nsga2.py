"""NSGA-II front with pymoo on the N-variable problem, as in the paper (section 2).

The problem has one variable per robot (x in [0, 1]^N) and minimises (-L, -G) with
L = sum_n f(x_n), G = N g(mean x). pymoo's NSGA-II runs with freshly built default operators
(float random sampling, SBX crossover eta 15 p 0.9, polynomial mutation eta 20, rank and
crowding survival) and an explicit seed, for a fixed number of generations; the front is the
non-dominated set of the final population.
"""

from __future__ import annotations

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.problem import Problem
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.operators.sampling.rnd import FloatRandomSampling
from pymoo.optimize import minimize

from swarm_ta_env.config import check_range
from swarm_ta_env.pareto.front import (
    DEFAULT_N_GEN,
    DEFAULT_POP_SIZE,
    DEFAULT_SEED,
    ParetoFront,
    method_settings,
)
from swarm_ta_env.scenarios import Scenario


class SwarmFitnessProblem(Problem):
    """min (-sum_n f(x_n), -N g(mean x)) over x in [0, 1]^N, evaluated for a whole population.

    Args:
        scenario: the landscape (f, g), both vectorised numpy callables.
        n_robots: N, the number of variables.
    """

    def __init__(self, scenario: Scenario, n_robots: int) -> None:
        check_range("n_robots", n_robots, 1, integer=True)
        super().__init__(n_var=int(n_robots), n_obj=2, xl=0.0, xu=1.0)
        self.scenario = scenario

    def objectives(self, X: np.ndarray) -> np.ndarray:
        """float64[P, 2] of (L, G) (maximised, summed over robots) for genomes float64[P, N]."""
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != self.n_var:
            raise ValueError(f"genomes must have shape (P, {self.n_var}), got {X.shape}")
        local = np.asarray(self.scenario.f(X.reshape(-1)), dtype=np.float64).reshape(X.shape).sum(axis=1)
        global_ = self.n_var * np.asarray(self.scenario.g(X.mean(axis=1)), dtype=np.float64)
        return np.column_stack((local, global_))

    # pymoo's hook signature; it passes no extra arguments when requires_kwargs is False
    def _evaluate(self, X: np.ndarray, out: dict, *args: object, **kwargs: object) -> None:
        out["F"] = -self.objectives(X)


def nsga2_front(scenario: Scenario, n_robots: int = 20, pop_size: int = DEFAULT_POP_SIZE,
                n_gen: int = DEFAULT_N_GEN, seed: int = DEFAULT_SEED) -> ParetoFront:
    """NSGA-II's final non-dominated set as a :class:`ParetoFront` (``error_bound`` None).

    Args:
        scenario: the landscape.
        n_robots: N >= 1 (number of decision variables).
        pop_size: NSGA-II population (>= 4; offspring per generation = pop_size).
        n_gen: generations (>= 1); cost is pop_size * n_gen evaluations.
        seed: the run's random seed (pymoo seeds a numpy Generator from it).
    """
    check_range("n_robots", n_robots, 1, integer=True)
    settings = method_settings("nsga2", pop_size=pop_size, n_gen=n_gen, seed=seed)
    return _nsga2_front(scenario, int(n_robots), settings)


def _nsga2_front(scenario: Scenario, n_robots: int, settings: dict) -> ParetoFront:
    pop_size, n_gen, seed = settings["pop_size"], settings["n_gen"], settings["seed"]
    problem = SwarmFitnessProblem(scenario, n_robots)
    # fresh operator objects: pymoo's defaults are instances shared between NSGA2 objects
    algorithm = NSGA2(pop_size=pop_size, sampling=FloatRandomSampling(), crossover=SBX(eta=15, prob=0.9),
                      mutation=PM(eta=20), eliminate_duplicates=True)
    result = minimize(problem, algorithm, ("n_gen", n_gen), seed=seed, verbose=False)
    X = np.atleast_2d(result.X)
    points = problem.objectives(X)
    return ParetoFront.from_points(points[:, 0], points[:, 1], "nsga2", n_robots, settings, X,
                                   None, scenario.name)
