"""The event simulator's scenarios (``momtsp reproduce replan``): plans part-way after an event.

On each of the first instances of N50A3 (the paper's robot scenario) and N100A4, the robots execute one
plan: the greedy construction for lambda proportional to (1, A), improved by the project's local search
on that Tchebycheff scalarisation to a local optimum (``max(f1, A f2)`` is least near ``f1 = A f2``: the
work shared evenly among the ``A`` robots; equal weights would minimise f1 alone, one long tour). They drive it at unit speed; at 25 % or 50 % of its
makespan one robot fails (drawn among those with stops left, seeded per instance) or 10 % new targets
appear (uniform in the unit square, seeded). A scenario set is named ``"<size> <kind>"``:
``N50A3 fail@25%``, ``N100A4 add@50%``, ...; ``<size> start`` is the fresh plan (every robot at the
depot), for comparing the same methods on situations and on fresh starts. Objectives of a re-plan are
the whole plan's (what was travelled counts); HV uses the paper's reference point of the size.
"""

from __future__ import annotations

import numpy as np

from momtsp_env import Failure, Instance, NewTargets, Situation, dataset, situation_after
from momtsp_env.events import plan_end, position_at
from solvers.encoding import decode, encode
from solvers.greedy import greedy_routes
from solvers.local_search import improve

__all__ = [
    "SIZES",
    "KINDS",
    "SCENARIO_SETS",
    "executed_plan",
    "scenario_events",
    "scenario",
    "scenario_situations",
    "base_set",
]

#: sizes and how many of their instances (the first of each standard set)
SIZES = {"N50A3": 10, "N100A4": 3}
#: the event of each scenario: (kind, fraction of the makespan)
KINDS = {
    "start": (None, 0.0),
    "fail@25%": ("fail", 0.25),
    "fail@50%": ("fail", 0.5),
    "add@25%": ("add", 0.25),
    "add@50%": ("add", 0.5),
}
SCENARIO_SETS = tuple(f"{size} {kind}" for size in SIZES for kind in KINDS)


def plan_preference(n_agents: int) -> np.ndarray:
    """The executed plan's preference: (1, A), normalised."""
    return np.array([1.0, float(n_agents)]) / (1.0 + n_agents)


def base_set(set_name: str) -> str:
    """The standard set a scenario set is drawn from (``"N50A3 fail@25%"`` -> ``"N50A3"``); others as given."""
    return set_name.split(" ")[0] if set_name in SCENARIO_SETS else set_name


def executed_plan(instance: Instance) -> list[list[int]]:
    """The plan the robots execute: greedy for :func:`plan_preference`, then the local search to a local optimum."""
    lam = plan_preference(instance.n_agents)
    routes = greedy_routes(instance, lam)
    x = improve(
        encode(routes, instance.n)[None],
        instance.dist,
        lam[None],
        seeds=np.array([0]),
        scalarization="tchebycheff",
        max_steps=10**6,
    )[0]
    return decode(x, instance.n, instance.n_agents)


def scenario_events(instance: Instance, index: int, kind: str) -> tuple[list[list[int]], list]:
    """The executed plan of ``instance`` (the ``index``-th of its set) and the events of scenario ``kind``
    (:data:`KINDS`; none for ``start``)."""
    if kind not in KINDS:
        raise ValueError(f"scenario kind must be one of {list(KINDS)}, got {kind!r}")
    event, fraction = KINDS[kind]
    plan = executed_plan(instance)
    if event is None:
        return plan, []
    t = fraction * plan_end(instance, plan)
    rng = np.random.default_rng([index, list(KINDS).index(kind)])
    if event == "fail":
        busy = [k for k, route in enumerate(plan) if len(position_at(instance, route, t)[0]) < len(route)]
        return plan, [Failure(t, int(rng.choice(busy)))]
    return plan, [NewTargets(t, rng.random((max(1, round(0.1 * instance.n)), 2)))]


def scenario(instance: Instance, index: int, kind: str) -> Situation:
    """The situation of scenario ``kind`` (:data:`KINDS`) on ``instance``, the ``index``-th of its set."""
    if KINDS.get(kind, (0,))[0] is None:
        return Situation.start(instance)
    plan, events = scenario_events(instance, index, kind)
    return situation_after(instance, plan, events)


def scenario_situations(set_name: str, count: int | None = None) -> list[Situation]:
    """The situations of scenario set ``set_name`` (:data:`SCENARIO_SETS`), the first ``count`` (default:
    :data:`SIZES`)."""
    if set_name not in SCENARIO_SETS:
        raise ValueError(f"unknown scenario set {set_name!r}; valid are {list(SCENARIO_SETS)}")
    size, kind = set_name.split(" ")
    count = SIZES[size] if count is None else min(count, SIZES[size])
    return [scenario(inst, i, kind) for i, inst in enumerate(dataset(size)[:count])]
