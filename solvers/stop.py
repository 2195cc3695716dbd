"""When a search stops: one object read by every loop that can be cut short (the MOEAs' generation loop,
MOGLS, the reference sweep, CAMO under a wall-clock limit), as PyVRP's ``stop`` criteria are.

A :class:`Stop` says at most how many generations (iterations, sweeps) and at most how many wall-clock
seconds; :meth:`Stop.start` gives the :class:`StopClock` of one run. A loop checks the clock after each
unit of work, so the first unit always runs; a loop of like units (the MOEAs' generations) stops where the
next, as long as the last, would end past the limit, the others after the unit that crosses it.
The solver configs keep their own fields (``n_gen`` or ``n_iter``, ``time_limit``: the cache keys of the
committed results are made of them) and each builds its :class:`Stop` in one place (``config.stop``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

__all__ = [
    "Stop",
    "StopClock",
    "NO_GENERATION_CAP",
    "LIMIT_SLACK",
    "BUDGETS",
    "SCALED_FROM",
    "DEPTH",
    "ROUTE_FROM",
    "crossover_of",
    "within_limit",
    "stop_of",
    "ls_depth",
    "with_stop",
    "as_paper_budget",
]

#: a generation count no run reaches: the value of ``n_gen`` / ``n_iter`` that leaves ``time_limit`` alone
#: to stop a run (the scaling artefact's timed rows; their cache keys hold this number)
NO_GENERATION_CAP = 10**9
#: a run's last unit of work, and what a solver does after its search (the replay of its plans), may take it
#: past its limit: the tables count a run as within a limit up to this factor of it ("equal time")
LIMIT_SLACK = 1.1
#: the budgets an evolutionary config may name (its ``budget`` field): "scaled" (the default), the paper's
#: generation count and a local search whose depth (``ls_steps``, improving moves per search) grows in
#: proportion to n beyond :data:`SCALED_FROM` targets (the paper's 30 moves per 100 targets held: chosen from
#: the HV-against-budget curves of results/moea/budget/), or with a ``time_limit`` the limit alone stopping
#: the run (the time given is used, however few generations n needs); "paper", the fields as they are (the
#: paper's fixed counts, a ``time_limit`` capping them: the paper's tables)
BUDGETS = ("paper", "scaled")
#: the size up to which a "scaled" budget is the paper's: the paper's largest training size
SCALED_FROM = 100
#: the field of a config that a "scaled" budget grows with n
DEPTH = "ls_steps"
#: the size from which a "scaled" budget's ``crossover="auto"`` is the route exchange (below: order crossover):
#: under 10 s NSGA-II with it was ahead at N500A10 and N1000A20 on 12 instances each (paired Wilcoxon, p = 0.005),
#: level at N20A2-N200A6 at 4,000 generations but 1.1-1.6x slower there (results/moea/crossover/)
ROUTE_FROM = 500


def within_limit(seconds: float, limit: float) -> bool:
    """Whether a run of ``seconds`` counts as within the wall-clock ``limit`` (:data:`LIMIT_SLACK`)."""
    return seconds <= LIMIT_SLACK * limit


@dataclass(frozen=True)
class Stop:
    """At most ``generations`` units of work (None: no cap) and at most ``seconds`` of wall time (None: no
    limit); with neither, the loop runs to its own end (the reference sweep's steps, CAMO's preferences)."""

    generations: int | None = None
    seconds: float | None = None

    def __post_init__(self) -> None:
        if self.generations is not None and (
            isinstance(self.generations, bool) or not isinstance(self.generations, int) or self.generations < 1
        ):
            raise ValueError(f"generations must be an int >= 1 or None, got {self.generations!r}")
        if self.seconds is not None and not (
            isinstance(self.seconds, (int, float))
            and not isinstance(self.seconds, bool)
            and math.isfinite(self.seconds)
            and self.seconds > 0
        ):
            raise ValueError(f"seconds must be a positive finite number or None, got {self.seconds!r}")

    def start(self) -> StopClock:
        """The clock of a run starting now."""
        return StopClock(self)


@dataclass
class StopClock:
    """One run's clock under its :class:`Stop` (started when made)."""

    stop: Stop
    begin: float = field(default_factory=time.perf_counter)

    def elapsed(self) -> float:
        """Seconds since the run started."""
        return time.perf_counter() - self.begin

    def seconds_left(self) -> float:
        """Seconds left of the limit (``inf`` without one; negative past it)."""
        return math.inf if self.stop.seconds is None else self.stop.seconds - self.elapsed()

    def out_of_time(self, next_unit: float = 0.0) -> bool:
        """Whether a unit of work of ``next_unit`` seconds started now would end past the limit (with 0: whether
        the limit has passed)."""
        return self.seconds_left() <= next_unit

    def more(self, generations: int) -> bool:
        """Whether a run that has done ``generations`` units of work may start another: the cap only (the
        time is checked after each unit, so the first always runs)."""
        return self.stop.generations is None or generations < self.stop.generations

    def overrun(self) -> float:
        """Seconds past the limit (0 within it or without one)."""
        return 0.0 if self.stop.seconds is None else max(0.0, self.elapsed() - self.stop.seconds)


def stop_of(config) -> Stop:
    """The :class:`Stop` of a solver config: its generations field (named by its class's ``GENERATIONS``,
    e.g. ``"n_gen"``, ``"n_iter"``; none for a class without one) and its ``time_limit``; under a "scaled"
    ``budget`` (:data:`BUDGETS`) a ``time_limit`` alone where it has one."""
    field_name = getattr(type(config), "GENERATIONS", None)
    count = getattr(config, field_name) if field_name else None
    if getattr(config, "budget", "paper") == "scaled" and config.time_limit is not None:
        return Stop(None, config.time_limit)
    return Stop(count, config.time_limit)


def ls_depth(config, n: int) -> int:
    """The local search's depth (improving moves per search) of ``config`` on ``n`` targets: its ``ls_steps``,
    in proportion to n beyond :data:`SCALED_FROM` under a "scaled" budget."""
    steps = getattr(config, DEPTH)
    if getattr(config, "budget", "paper") != "scaled":
        return steps
    return math.ceil(steps * max(1.0, n / SCALED_FROM))


def crossover_of(config, n: int | None) -> str | None:
    """The crossover ``config`` runs on ``n`` targets: its ``crossover`` field, "auto" resolved ("route" under a
    "scaled" budget from :data:`ROUTE_FROM` targets on, else "ox"; None where ``n`` is None and it depends on n);
    None for a config without the field."""
    value = getattr(config, "crossover", None)
    if value != "auto":
        return value
    if getattr(config, "budget", "paper") != "scaled":
        return "ox"
    return None if n is None else ("route" if n >= ROUTE_FROM else "ox")


def with_stop(config, stop: Stop):
    """``config`` with its stopping fields set from ``stop`` and a ``budget`` field set to "paper" (a scaled
    budget cannot hold a generation cap beside a time limit; the fields then mean what they say, the local
    search's depth included); the other fields unchanged."""
    field_name = getattr(type(config), "GENERATIONS", None)
    if field_name is None and stop.generations is not None:
        raise ValueError(f"{type(config).__name__} has no generations field to take {stop.generations}")
    fields = ({field_name: stop.generations or NO_GENERATION_CAP} if field_name else {}) | (
        {"budget": "paper"} if hasattr(config, "budget") else {}
    )
    return dataclasses.replace(config, time_limit=stop.seconds, **fields)


def as_paper_budget(config, n: int | None):
    """The "paper"-budget config that computes as ``config`` does on instances of ``n`` targets, or ``config``
    itself where there is none (not "scaled", or ``n`` None: sizes not all the same): a "scaled" config's
    local-search depth set to :func:`ls_depth` and, with a ``time_limit``, its generations to
    :data:`NO_GENERATION_CAP`; a ``crossover="auto"`` set to what :func:`crossover_of` gives (where it can). The
    solvers run the config this gives, and the store keys a solve by it, so that equal runs share their cached
    results."""
    fields: dict[str, object] = {}
    crossover = crossover_of(config, n)
    if getattr(config, "crossover", None) == "auto" and crossover is not None:
        fields["crossover"] = crossover
    if getattr(config, "budget", "paper") == "scaled" and n is not None:
        fields |= {"budget": "paper", DEPTH: ls_depth(config, n)}
        if config.time_limit is not None:
            fields[type(config).GENERATIONS] = NO_GENERATION_CAP
    return dataclasses.replace(config, **fields) if fields else config
