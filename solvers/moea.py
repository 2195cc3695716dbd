"""NSGA-II, NSGA-III and MOEA/D from pymoo, with the MTSP operators of :mod:`solvers.operators`.

The paper (CAMO, sec. V-A) fixes population sizes, iteration budgets and MOEA/D's neighbourhood;
it is silent on the variation operators, so these follow the MTSP GA literature: the delimiter
permutation encoding with order crossover (OX) and inversion mutation (Carter and Ragsdale 2006;
Singh and Baghel 2009), and, as in memetic MTSP/VRP algorithms (Lacomme et al. 2006), a bounded
first-improvement local search on a random weight vector applied to a share of the offspring.
"""

from __future__ import annotations

import dataclasses
import sys
import threading
import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from pymoo.algorithms.moo.moead import MOEAD
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.algorithms.moo.nsga3 import NSGA3
from pymoo.core.algorithm import Algorithm
from pymoo.decomposition.tchebicheff import Tchebicheff
from pymoo.operators.sampling.rnd import PermutationRandomSampling
from pymoo.operators.selection.tournament import TournamentSelection
from pymoo.util.ref_dirs import get_reference_directions
from tqdm.auto import tqdm

from momtsp_env import Residual, non_dominated

from .array_moea import ArrayMOEAD, ArrayNSGA2, ArrayNSGA3
from .base import Callback, Solver, prepare_once, tiny_instance
from .encoding import decode, encode
from .stop import BUDGETS, NO_GENERATION_CAP, Stop, as_paper_budget, stop_of, with_stop
from .operators import (
    CROSSOVERS,
    ArrayMating,
    CanonicalDuplicateElimination,
    InversionLocalSearch,
    MTSPProblem,
    PairCrossover,
    dominance_crowding_tournament,
    random_tournament,
)

__all__ = [
    "MOEAConfig",
    "NSGA2Config",
    "NSGA3Config",
    "MOEADConfig",
    "NSGA2Solver",
    "NSGA3Solver",
    "MOEADSolver",
    "PymooStepper",
    "run_generations",
    "ENGINES",
    "warm_start",
]


@dataclass
class MOEAConfig:
    """Fields shared by the pymoo-based MOEAs."""

    GENERATIONS: ClassVar[str] = "n_gen"
    """the field that caps the generations (:func:`solvers.stop.stop_of`)"""
    RANGES: ClassVar[dict] = {
        "n_gen": (1, None),
        "time_limit": (1e-6, None),
        "crossover_prob": (0.0, 1.0),
        "inversion_prob": (0.0, 1.0),
        "ls_prob": (0.0, 1.0),
        "ls_steps": (0, None),
        "ls_neighbors": (1, None),
        "ls_scalarization": ("weighted_sum", "tchebycheff"),
        "engine": ("array", "pymoo"),
        "budget": BUDGETS,
        "crossover": (*CROSSOVERS, "auto"),
    }
    LATER_FIELDS: ClassVar[dict] = {"budget": "paper", "crossover": "ox"}
    """fields added after results were cached, with the value that computes as before (the store's keys)"""

    n_gen: int = 4000
    """generations (MOEA/D: sweeps over all subproblems); the paper's 4,000"""
    time_limit: float | None = None
    """wall-clock limit in seconds; the run stops where the next generation, as long as the last, would end past it"""
    budget: str = "scaled"
    """"scaled": ``ls_steps`` up to 100 targets and in proportion to n beyond (30 moves per 100 targets), and
    with a ``time_limit`` the limit alone; "paper": the fields as they are, ``n_gen`` capping any
    ``time_limit`` (the paper's tables; :data:`solvers.stop.BUDGETS`)"""
    crossover: str = "ox"
    """"ox": order crossover on the giant tour; "route": a one-route selective route exchange (whole routes
    pass to the child, the rest re-inserted where they add least length; :func:`solvers.operators.route_exchange`);
    "auto": "route" under the "scaled" budget from 500 targets on, else "ox" (:func:`solvers.stop.crossover_of`;
    NSGA-II's default, where it was measured)"""
    crossover_prob: float = 0.9
    """probability that a mating applies the crossover (else the parents are copied); Deb et al.'s 0.9"""
    inversion_prob: float = 1.0
    """probability that an offspring gets an inversion (pymoo's default for permutations)"""
    ls_prob: float = 0.1
    """share of offspring improved by the local search (chosen by measurement: results/moea/tuning.md)"""
    ls_steps: int = 30
    """improving moves per local search at most (MOGLS's 30; the scaled budget deepens it beyond 100 targets)"""
    ls_neighbors: int = 10
    """granular local search: nearest neighbours per node a move may connect it to"""
    ls_scalarization: str = "weighted_sum"
    """local-search objective for a random weight vector: "weighted_sum" or "tchebycheff\""""
    progress: bool = True
    """show a tqdm progress bar"""
    engine: str = "array"
    """"array": the generation loop on plain arrays with pymoo's survival and decomposition functions
    (:mod:`solvers.array_moea`); "pymoo": pymoo's own ``Algorithm`` objects (the reference path)"""
    init: str | None = None
    """warm start: the registry name of a solver whose front opens the initial population (the rest
    random), e.g. "camo"; its solve time counts toward ``time_limit`` (the anytime hybrid)"""

    def crossover_op(self, problem: MTSPProblem) -> PairCrossover:
        """The configured crossover on ``problem``."""
        return CROSSOVERS[self.crossover](problem, self.crossover_prob)

    def mutation(self) -> InversionLocalSearch:
        return InversionLocalSearch(
            self.inversion_prob, self.ls_prob, self.ls_steps, self.ls_scalarization, self.ls_neighbors
        )


@dataclass
class NSGA2Config(MOEAConfig):
    """NSGA-II (Deb et al. 2002) with the paper's population of 100 and 4,000 generations."""

    RANGES: ClassVar[dict] = {**MOEAConfig.RANGES, "pop_size": (2, None)}

    crossover: str = "auto"
    """"auto" (the default): the route exchange under the "scaled" budget from 500 targets on, order crossover
    below and under the "paper" budget (:func:`solvers.stop.crossover_of`; results/moea/crossover/); "ox" or
    "route" to choose one"""
    pop_size: int = 100
    """population size (the paper's 100)"""


@dataclass
class NSGA3Config(MOEAConfig):
    """NSGA-III (Deb and Jain 2014): Das-Dennis reference directions, population = their number."""

    RANGES: ClassVar[dict] = {**MOEAConfig.RANGES, "n_ref_dirs": (2, None)}

    n_ref_dirs: int = 100
    """Das-Dennis reference directions for two objectives (100 = 99 partitions)"""


@dataclass
class MOEADConfig(MOEAConfig):
    """MOEA/D (Zhang and Li 2007), pymoo's, Tchebycheff decomposition."""

    RANGES: ClassVar[dict] = {
        **MOEAConfig.RANGES,
        "n_ref_dirs": (2, None),
        "n_neighbors": (2, None),
        "prob_neighbor_mating": (0.0, 1.0),
    }

    n_ref_dirs: int = 100
    """weight vectors = subproblems = population size"""
    n_neighbors: int = 15
    """neighbourhood size (the paper's 15)"""
    prob_neighbor_mating: float = 0.7
    """probability of mating within the neighbourhood (the paper's 0.7)"""


def warm_start(problem: Residual, init: str | None, seed: int, own_name: str) -> np.ndarray | None:
    """Encodings ``(k, n+A-1)`` of the front solver ``init`` finds on ``problem`` (None without one)."""
    if init is None:
        return None
    from . import available_solvers, get_solver

    if init == own_name or init not in available_solvers():
        valid = [s for s in available_solvers() if s != own_name]
        raise ValueError(f"init must name another registered solver ({valid}), got {init!r}")
    routes, _ = get_solver(init, progress=False).solve_residual(problem, seed=seed)
    return np.stack([encode(r, problem.n) for r in routes])


def prepare_warm_start(init: str | None) -> None:
    """Prepare the warm-start solver ``init`` (its model, its kernels), so that a timed solve measures solving;
    nothing for None or a name :func:`warm_start` will refuse."""
    from . import available_solvers, get_solver

    if init is not None and init in available_solvers():
        get_solver(init, progress=False).prepare()


def random_fill(X0: np.ndarray | None, size: int, n_var: int, seed: int) -> np.ndarray | None:
    """``X0`` completed to ``size`` rows by random permutations (pymoo's initial sampling array)."""
    if X0 is None:
        return None
    rng = np.random.default_rng(seed)
    fill = np.argsort(rng.random((max(0, size - len(X0)), n_var)), axis=1)
    return np.concatenate([X0, fill])[:size].astype(np.int64)


class PymooStepper:
    """A pymoo ``Algorithm`` behind the generation-loop interface of :func:`run_generations`.

    ``make(X0)`` builds the algorithm once the warm start ``initial()`` (if any) is known, so that
    the warm start's time counts as the run's."""

    def __init__(self, make, problem: MTSPProblem, stop: Stop, seed: int, initial=None) -> None:
        self.make, self.problem, self.seed, self.initial = make, problem, seed, initial
        self.n_gen = stop.generations or NO_GENERATION_CAP  # pymoo's own termination; the loop checks the time

    def initialize(self) -> None:
        self.algorithm = self.make(self.initial() if self.initial is not None else None)
        self.algorithm.setup(self.problem, termination=("n_gen", self.n_gen), seed=self.seed, verbose=False)
        self.done = 0

    def step(self) -> int | None:
        """Advance one generation (the first next() makes the initial population; MOEA/D's next()
        makes one offspring: a generation is a sweep)."""
        algorithm = self.algorithm
        while algorithm.has_next():
            algorithm.next()
            if algorithm.n_iter - 1 > self.done:
                self.done = algorithm.n_iter - 1
                return self.done
        return None

    def front(self) -> np.ndarray:
        return np.concatenate([self.algorithm.opt.get("F"), self.algorithm.pop.get("F")])

    def candidates(self) -> tuple[np.ndarray, np.ndarray]:
        # the final population and pymoo's optimum (NSGA-III's is only the front's members closest to
        # each reference direction; MOGLS's is its archive): the caller keeps the non-dominated ones
        X = np.concatenate([self.algorithm.opt.get("X"), self.algorithm.pop.get("X")]).astype(np.int64)
        return X, self.front()


#: say what is happening when a warm-up takes longer than this (seconds)
WARM_NOTICE_S = 1.0


def warm_up(name: str, solver_cls, cfg) -> None:
    """Solve a tiny instance once per process with ``cfg`` (2 generations, no bar) before a solver's
    progress bar starts (:func:`solvers.base.prepare_once`): its numba kernels compile there, not inside the
    bar's first step (whose time estimate would read hours). The first run after an install compiles for
    about a minute (numba caches the result on disk; later runs load it in about a second); a notice says
    so when it takes longer than :data:`WARM_NOTICE_S`."""
    auto = getattr(cfg, "crossover", None) == "auto"  # it may run either crossover: compile both
    quiet = [
        dataclasses.replace(with_stop(cfg, Stop(generations=2)), progress=False, init=None, **fixed)
        for fixed in ([{"crossover": "ox"}, {"crossover": "route"}] if auto else [{}])
    ]

    def work() -> None:
        start = time.perf_counter()
        notice = threading.Timer(
            WARM_NOTICE_S,
            lambda: print(
                f"{name}: compiling the numba kernels (once per install, about a minute; cached after that) ...",
                file=sys.stderr,
                flush=True,
            ),
        )
        notice.start()
        try:
            for config in quiet:
                solver_cls(config).solve(tiny_instance(), seed=0)
        finally:
            notice.cancel()
        if time.perf_counter() - start > WARM_NOTICE_S:
            print(f"{name}: kernels ready in {time.perf_counter() - start:.0f} s", file=sys.stderr, flush=True)

    prepare_once(f"{name} ox+route" if auto else name, work)


def run_generations(
    stepper,
    *,
    stop: Stop,
    progress: bool,
    callback: Callback | None,
    desc: str,
) -> tuple[np.ndarray, dict]:
    """Run ``stepper`` (``initialize()``, ``step() -> generations done``, ``front()``, ``candidates()``)
    until ``stop`` (its generations, or its seconds: it stops where the next generation, as long as the last,
    would end past them; the clock starts before ``initialize``, so a warm start counts); return the encodings of the final non-dominated candidates
    (by the search's own fitness: only those are replayed) and stats (``generations``, ``seconds``)."""
    clock = stop.start()
    stepper.initialize()
    done = 0
    capped = stop.generations is not None and stop.generations < NO_GENERATION_CAP  # else the clock alone stops it
    with tqdm(total=stop.generations if capped else None, desc=desc, disable=not progress, leave=False) as bar:
        while clock.more(done):
            started = clock.elapsed()
            generation = stepper.step()
            if generation is None:
                break
            bar.update(generation - done)
            done = generation
            if callback is not None:
                F = stepper.front()
                callback(done, F[non_dominated(F)])
            if clock.out_of_time(next_unit=clock.elapsed() - started):  # the next generation would end past it
                break
    X, F = stepper.candidates()
    return X[non_dominated(F)], {"generations": done, "seconds": clock.elapsed()}


def _ref_dirs(count: int) -> np.ndarray:
    """``count`` Das-Dennis weight vectors for two objectives, ``(count, 2)``."""
    return get_reference_directions("das-dennis", 2, n_partitions=count - 1)


ENGINES = ("array", "pymoo")


class _MOEASolver(Solver):
    def prepare(self) -> None:
        warm_up(f"{self.name} ({self.config.engine})", type(self), self.config)
        prepare_warm_start(self.config.init)

    def _algorithm(self, cfg, problem: MTSPProblem, X0: np.ndarray | None, seed: int) -> Algorithm:
        """pymoo's ``Algorithm`` (engine "pymoo"), its initial population ``X0`` if given."""
        raise NotImplementedError

    def _array_algorithm(self, cfg, problem: MTSPProblem, seed: int, initial):
        """The array algorithm of :mod:`solvers.array_moea` (engine "array")."""
        raise NotImplementedError

    def _sampling(self, X0: np.ndarray | None, size: int, problem: MTSPProblem, seed: int):
        X = random_fill(X0, size, problem.n_var, seed)
        return PermutationRandomSampling() if X is None else X

    def solve_residual(self, problem: Residual, *, seed: int, callback: Callback | None = None):
        cfg = as_paper_budget(self.config, problem.n)  # the budget on this instance's size
        if cfg.engine not in ENGINES:
            raise ValueError(f"engine must be one of {list(ENGINES)}, got {cfg.engine!r}")
        if cfg.progress:
            self.prepare()
        mtsp = MTSPProblem(problem)
        initial = (lambda: warm_start(problem, cfg.init, seed, self.name)) if cfg.init is not None else None
        stop = stop_of(cfg)
        if cfg.engine == "pymoo":
            stepper = PymooStepper(lambda X0: self._algorithm(cfg, mtsp, X0, seed), mtsp, stop, seed, initial)
        else:
            stepper = self._array_algorithm(cfg, mtsp, seed, initial)
        X, info = run_generations(
            stepper,
            stop=stop,
            progress=cfg.progress,
            callback=callback,
            desc=f"{self.name} {problem.instance.name}".strip(),
        )
        return [decode(x, problem.n, problem.n_agents) for x in X], info


class NSGA2Solver(_MOEASolver):
    name = "nsga2"

    def _algorithm(self, cfg, problem, X0, seed):
        selection = TournamentSelection(func_comp=dominance_crowding_tournament)
        return NSGA2(
            pop_size=cfg.pop_size,
            sampling=self._sampling(X0, cfg.pop_size, problem, seed),
            mating=ArrayMating(selection, cfg.crossover_op(problem), cfg.mutation()),
            eliminate_duplicates=CanonicalDuplicateElimination(problem),
        )

    def _array_algorithm(self, cfg, problem, seed, initial):
        return ArrayNSGA2(problem, cfg.crossover_op(problem), cfg.mutation(), cfg.pop_size, seed, initial)


class NSGA3Solver(_MOEASolver):
    name = "nsga3"

    def _algorithm(self, cfg, problem, X0, seed):
        ref_dirs = _ref_dirs(cfg.n_ref_dirs)
        return NSGA3(
            ref_dirs=ref_dirs,
            pop_size=len(ref_dirs),
            sampling=self._sampling(X0, len(ref_dirs), problem, seed),
            mating=ArrayMating(
                TournamentSelection(func_comp=random_tournament), cfg.crossover_op(problem), cfg.mutation()
            ),
            eliminate_duplicates=CanonicalDuplicateElimination(problem),
        )

    def _array_algorithm(self, cfg, problem, seed, initial):
        return ArrayNSGA3(problem, cfg.crossover_op(problem), cfg.mutation(), _ref_dirs(cfg.n_ref_dirs), seed, initial)


class MOEADSolver(_MOEASolver):
    name = "moead"

    def _algorithm(self, cfg, problem, X0, seed):
        ref_dirs = _ref_dirs(cfg.n_ref_dirs)
        return MOEAD(
            ref_dirs=ref_dirs,
            n_neighbors=cfg.n_neighbors,
            prob_neighbor_mating=cfg.prob_neighbor_mating,
            decomposition=Tchebicheff(),
            sampling=self._sampling(X0, len(ref_dirs), problem, seed),
            mating=ArrayMating(None, cfg.crossover_op(problem), cfg.mutation()),
        )

    def _array_algorithm(self, cfg, problem, seed, initial):
        return ArrayMOEAD(
            problem,
            cfg.crossover_op(problem),
            cfg.mutation(),
            _ref_dirs(cfg.n_ref_dirs),
            cfg.n_neighbors,
            cfg.prob_neighbor_mating,
            seed,
            initial,
        )
