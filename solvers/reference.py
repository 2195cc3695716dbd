"""A strong reference front for instances of any size: an epsilon-constraint sweep with PyVRP.

For a makespan bound eps, PyVRP (iterated local search since 0.14) minimises the total length with
at most ``n_agents`` routes, each of length <= eps (``max_distance``). The sweep:

1. the unconstrained min-sum solution gives the top of the range (its makespan ``M0``);
2. bisection on eps between ``max_i 2 d(0, i)`` (no route can be shorter) and ``M0`` finds the
   smallest makespan PyVRP can meet, ``eps_min``;
3. a descent from ``M0`` to ``eps_min`` in at most ``n_eps`` solves: each next bound is just
   below the makespan of the last solution found (the classic epsilon-constraint step, so sparse
   parts of the front are not skipped), and at least one grid step ``(M0 - eps_min) / n_eps``
   below the previous bound (so the whole range is covered within the budget);
4. the lowest-makespan solution is pushed further down by the project's local search on a
   makespan-heavy weighted sum;
5. polishing of the high-makespan end, where a VRP solver is weakest: a strong TSP tour (PyVRP with
   one vehicle) is split optimally (Prins' split, at most ``n_agents`` consecutive segments) for
   ``n_polish`` bounds, and every route is then re-optimised as a TSP by the project's local search.

Re-planning (:class:`momtsp_env.Residual`): each robot away from the depot is a vehicle type of its
own that starts at a depot placed where the robot is and ends at the depot; robots at the depot with
the same travelled distance share one. A robot's ``max_distance`` is the bound minus what it has
travelled, and a bound below any robot's way home (or the failed robots' longest) is infeasible
without a solve. The giant-tour polish (step 5) needs interchangeable robots, so it runs only when
every robot is at the depot with the same offset.

PyVRP works in integers: distances are scaled so that the instance's longest distance becomes
``resolution`` units and rounded (a fixed factor overflowed PyVRP's arithmetic on instances in
large units, where it then never returned); the problem's data (distances as one matrix) is built once
and only its vehicle types change per bound. Every returned solution is re-scored through
:func:`momtsp_env.replay`. ``time_limit`` bounds the whole sweep's wall time: each PyVRP solve gets at
most what is left of it, and no solve or split starts after it. PyVRP is an optional extra
(``pip install momtsp[reference]``).
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass
from typing import ClassVar

import numba as nb
import numpy as np
from tqdm.auto import tqdm

from momtsp_env import Instance, Residual

from .base import Callback, Solver, prepare_once, tiny_instance
from .stop import StopClock, stop_of
from .encoding import decode, encode
from .local_search import WEIGHTED_SUM, fresh_origin, improve, local_search, neighbor_lists

__all__ = ["ReferenceConfig", "ReferenceSolver", "split_tour"]


@dataclass
class ReferenceConfig:
    """Budget of the epsilon-constraint sweep."""

    RANGES: ClassVar[dict] = {
        "n_eps": (1, None),
        "time_per_solve": (1e-3, None),
        "bisection_steps": (0, None),
        "n_polish": (0, None),
        "resolution": (1.0, 1e12),
        "time_limit": (1e-6, None),
    }

    n_eps: int = 30
    """makespan bounds solved by PyVRP in the descent"""
    time_per_solve: float = 2.0
    """seconds of PyVRP search per bound"""
    bisection_steps: int = 8
    """PyVRP solves spent finding the smallest reachable makespan"""
    n_polish: int = 200
    """bounds for which the strong TSP tour is split optimally (cheap: no PyVRP call)"""
    resolution: float = 1e6
    """integer units of the instance's longest distance in PyVRP's arithmetic (distances are scaled
    by ``resolution / max distance`` and rounded)"""
    time_limit: float | None = None
    """wall-clock limit of the whole sweep in seconds (each PyVRP solve is cut to what is left; the first
    always runs, and the one local search of step 4 finishes)"""
    progress: bool = True
    """show a tqdm progress bar"""


def _pyvrp():
    try:
        import pyvrp
        from pyvrp import stop
    except ImportError as exc:  # pragma: no cover - exercised where pyvrp is absent
        raise ImportError(
            "the 'reference' solver needs PyVRP: pip install 'momtsp[reference]' (or pip install pyvrp)"
        ) from exc
    return pyvrp, stop


class _VRP:
    """One PyVRP model per residual problem; ``solve(eps)`` re-solves with a new makespan bound."""

    def __init__(self, problem: Residual, resolution: float) -> None:
        pyvrp, self.stop = _pyvrp()
        longest = float(problem.dist.max())
        self.problem, self.scale = problem, resolution / longest if longest > 0 else 1.0
        self.dist = np.rint(problem.dist * self.scale).astype(np.int64)
        self.pyvrp = pyvrp
        # robots that start alike (same row, same offset) share a vehicle type: {(start, offset): agents}
        self.types: dict[tuple[int, float], list[int]] = {}
        for r, (start, offset) in enumerate(zip(problem.starts.tolist(), problem.offsets.tolist())):
            self.types.setdefault((start, offset), []).append(r)

        self.data = self._base_data()

    def _base_data(self):
        """The problem's PyVRP data, built once (its vehicle types are replaced per bound): the depot,
        the targets, a depot per robot away from it, and the scaled distances as one matrix."""
        m, n = self.pyvrp.Model(), self.problem.n
        locs = [m.add_location(float(x), float(y)) for x, y in self.problem.coords]
        depots = {0: m.add_depot(locs[0])}
        for loc in locs[1 : n + 1]:
            m.add_client(loc)
        for row in range(n + 1, len(locs)):
            depots[row] = m.add_depot(locs[row])
        self.depot_of = {row: index for index, row in enumerate(depots)}  # augmented row -> PyVRP depot index
        m.add_vehicle_type()
        data = m.data()
        # location i is row i of the augmented matrix: the distances in one array, not n^2 add_edge calls
        return data.replace(distance_matrices=[self.dist], duration_matrices=[np.zeros_like(self.dist)])

    def _data(self, vehicles: int | None, eps: float | None):
        """The data with this bound's vehicle types: per start, its robots (or ``vehicles``) and ``eps``."""
        types = []
        for (start, offset), agents in self.types.items():
            kwargs = {} if eps is None else {"max_distance": int(np.floor((eps - offset) * self.scale))}
            types.append(
                self.pyvrp.VehicleType(
                    num_available=vehicles or len(agents), start_depot=self.depot_of[start], end_depot=0, **kwargs
                )
            )
        return self.data.replace(vehicle_types=types)

    def feasible_bound(self, eps: float) -> bool:
        """Can every robot at least drive home within ``eps`` (and the failed ones' longest fit)?"""
        p = self.problem
        home = p.offsets + p.dist[p.starts, 0]
        return bool(eps >= home.max() and eps >= p.base[1])

    def solve(self, eps: float | None, seconds: float, seed: int, vehicles: int | None = None):
        """Routes (residual format, ``n_agents`` lists) of the best feasible solution, or ``None``."""
        if eps is not None and not self.feasible_bound(eps):
            return None
        data = self._data(vehicles, eps)
        with warnings.catch_warnings():  # PyVRP warns when a bound is infeasible: expected in bisection
            warnings.simplefilter("ignore")
            res = self.pyvrp.solve(data, self.stop.MaxRuntime(seconds), seed=seed, display=False, collect_stats=False)
        best = res.best
        if not best.is_feasible():
            return None
        a = self.problem.n_agents
        routes: list[list[int]] = [[] for _ in range(a)]
        free = [list(agents) for agents in self.types.values()]
        for route in best.routes():
            stops = [act.idx + 1 for act in route if act.is_client()]
            if not stops:
                continue
            pool = free[route.vehicle_type()]
            if not pool:
                return None
            routes[pool.pop(0)] = stops
        return routes


@nb.njit(cache=True)
def _split(tour, dist, a, eps):
    """Prins' split of ``tour`` (nodes, 1-based) into <= a consecutive routes of length <= eps
    minimising the total; returns the cut positions (len a+1 with -1 padding) or all -1."""
    n = tour.size
    inf = np.inf
    best = np.full((a + 1, n + 1), inf)
    prev = np.full((a + 1, n + 1), -1, dtype=np.int64)
    best[0, 0] = 0.0
    for k in range(1, a + 1):
        for i in range(n):
            if best[k - 1, i] == inf:
                continue
            length = dist[0, tour[i]]
            for j in range(i, n):
                if j > i:
                    length += dist[tour[j - 1], tour[j]]
                closed = length + dist[tour[j], 0]
                if closed > eps:
                    break
                cand = best[k - 1, i] + closed
                if cand < best[k, j + 1]:
                    best[k, j + 1] = cand
                    prev[k, j + 1] = i
    cuts = np.full(a + 1, -1, dtype=np.int64)
    k_best, value = -1, inf
    for k in range(1, a + 1):
        if best[k, n] < value:
            value, k_best = best[k, n], k
    if k_best < 0:
        return cuts
    pos = n
    for k in range(k_best, 0, -1):
        cuts[k] = pos
        pos = prev[k, pos]
    cuts[0] = 0
    return cuts


def split_tour(instance: Instance, tour: list[int], eps: float) -> list[list[int]] | None:
    """Optimal split of a giant ``tour`` into <= n_agents routes of length <= eps, or ``None``."""
    a = instance.n_agents
    cuts = _split(np.asarray(tour, dtype=np.int64), instance.dist, a, float(eps))
    if cuts[0] < 0:
        return None
    used = [int(c) for c in cuts if c >= 0]
    routes = [list(tour[used[k] : used[k + 1]]) for k in range(len(used) - 1)]
    return routes + [[] for _ in range(a - len(routes))]


def _reoptimise(instance: Instance, routes: list[list[int]], nbr: np.ndarray, seed: int) -> list[list[int]]:
    """Each route improved as a single TSP (the project's local search, total length only)."""
    out = []
    for k, route in enumerate(routes):
        if len(route) < 4:
            out.append(route)
            continue
        nodes = np.asarray([0, *route])
        sub = Instance(instance.coords[nodes], 1, dist=instance.dist[np.ix_(nodes, nodes)])
        m = len(route)
        x = encode([list(range(1, m + 1))], m)
        sub_nbr = neighbor_lists(sub.dist, min(10, nbr.shape[1]))
        y, _ = local_search(
            x,
            sub.dist,
            sub_nbr,
            m,
            1,
            np.array([1.0, 0.0]),
            np.zeros(2),
            np.ones(2),
            WEIGHTED_SUM,
            10**6,
            seed + k,
            *fresh_origin(1),
        )
        out.append([int(nodes[v + 1]) for v in y])
    return out


def _lowest_bound(problem: Residual) -> float:
    """No plan has a smaller makespan: every robot drives home, every target is reached by some robot
    and left for the depot, and the failed robots' longest counts (fresh: ``max_i 2 d(0, i)``)."""
    p, n = problem, problem.n
    reach = (p.offsets[:, None] + p.dist[p.starts][:, 1 : n + 1]).min(axis=0) + p.dist[1 : n + 1, 0]
    return float(max(reach.max(), (p.offsets + p.dist[p.starts, 0]).max(), p.base[1]))


class ReferenceSolver(Solver):
    name = "reference"

    def prepare(self) -> None:
        quick = dataclasses.replace(
            self.config, time_per_solve=0.01, n_eps=1, bisection_steps=1, n_polish=2, time_limit=None, progress=False
        )
        prepare_once("reference", lambda: ReferenceSolver(quick).solve(tiny_instance()))

    def solve_residual(self, problem: Residual, *, seed: int, callback: Callback | None = None):
        cfg = self.config
        clock = stop_of(cfg).start()
        vrp = _VRP(problem, cfg.resolution)
        total = 2 + cfg.bisection_steps + cfg.n_eps
        bar = tqdm(
            total=total, desc=f"reference {problem.instance.name}".strip(), disable=not cfg.progress, leave=False
        )
        sweep = _Sweep(problem, vrp, cfg, clock, bar)
        free = sweep.solve(None, seed)  # unconstrained min-sum
        top = sweep.makespan(free)
        giant = None
        if problem.symmetric and not sweep.out_of_time():
            tsp = sweep.solve(None, seed + 1, vehicles=1)  # strong giant tour
            giant = [v for r in tsp for v in r]
        hi = sweep.bisect(_lowest_bound(problem), top, seed + 2)
        sweep.epsilon_steps(hi, top, seed + 100)
        bar.close()
        hi = sweep.polish(hi, top, giant, seed)
        if callback is not None:
            callback(1, np.array([problem.objectives(r) for r in sweep.solutions]))
        return sweep.solutions, {"seconds": clock.elapsed(), "eps_min": hi, "eps_max": top}


class _Sweep:
    """The epsilon-constraint sweep of one instance: every solution found, in the order found."""

    def __init__(self, problem: Residual, vrp: _VRP, cfg, clock: StopClock, bar) -> None:
        self.problem, self.vrp, self.cfg, self.clock, self.bar = problem, vrp, cfg, clock, bar
        self.solutions: list[list[list[int]]] = []

    def out_of_time(self) -> bool:
        return self.seconds_left() <= 0

    def makespan(self, routes) -> float:
        return float(self.problem.objectives(routes)[1])

    def seconds_left(self) -> float:
        return self.clock.seconds_left()

    def solve(self, eps: float | None, seed: int, vehicles: int | None = None):
        """One PyVRP solve under makespan bound ``eps``, for ``time_per_solve`` seconds or what is left
        of the limit (at least 10 ms: the first solve always runs); a feasible result joins the
        solutions (but the single-vehicle giant tour)."""
        seconds = max(0.01, min(self.cfg.time_per_solve, self.seconds_left()))
        found = self.vrp.solve(eps, seconds, seed, vehicles=vehicles)
        self.bar.update(1)
        if found is not None and vehicles is None:
            self.solutions.append(found)
        return found

    def bisect(self, lo: float, hi: float, seed: int) -> float:
        """Bisection on the makespan bound between ``lo`` and ``hi``; returns the lowest makespan found."""
        for step in range(self.cfg.bisection_steps):
            if self.out_of_time():
                break
            found = self.solve(0.5 * (lo + hi), seed + step)
            if found is None:
                lo = 0.5 * (lo + hi)
            else:
                hi = self.makespan(found)
        return hi

    def epsilon_steps(self, hi: float, top: float, seed: int) -> None:
        """``n_eps`` bounds from ``top`` down, each just below the last makespan found."""
        grid = (top - hi) / self.cfg.n_eps
        eps, last = top, top
        for k in range(self.cfg.n_eps):
            if self.out_of_time():
                break
            eps = min(last * (1 - 1e-9), eps - grid)
            if eps < hi:  # below the bisection's best: plain epsilon steps until PyVRP fails
                eps = last * (1 - 1e-9)
            found = self.solve(float(eps), seed + k)
            if found is not None:
                last = self.makespan(found)
            elif eps < hi:
                break

    def polish(self, hi: float, top: float, giant: list[int] | None, seed: int) -> float:
        """Both ends of the front: the local search on a makespan-heavy weighted sum from the lowest
        makespan found, then (with a ``giant`` tour) ``n_polish`` splits of it, each route
        re-optimised; returns the lowest makespan."""
        p = self.problem
        lowest = min(self.solutions, key=self.makespan)
        y = improve(
            encode(lowest, p.n)[None],
            None,
            np.array([0.01, 0.99]),
            seeds=np.array([seed]),
            scalarization="weighted_sum",
            max_steps=10**6,
            neighbors=10,
            residual=p,
        )[0]
        self.solutions.append(decode(y, p.n, p.n_agents))
        hi = min(hi, self.makespan(self.solutions[-1]))
        if giant is None:
            return hi
        inst, offset = p.instance, float(p.offsets[0])
        nbr = neighbor_lists(inst.dist, 10)
        for k, eps in enumerate(np.linspace(hi, top, self.cfg.n_polish)):
            if self.out_of_time():
                break
            routes = split_tour(inst, giant, float(eps) - offset)
            if routes is not None:
                self.solutions.append(_reoptimise(inst, routes, nbr, seed + k))
        return hi
