"""CAMO under a wall-clock limit (camo.anytime): which preferences and starts fit, and the solver's time_limit."""

import time

import numpy as np
import pytest

from camo.anytime import anytime_decode, coarse_to_fine
from momtsp_env import uniform, uniform_preferences
from solvers import get_solver


@pytest.mark.parametrize("count", [1, 2, 3, 5, 11, 101])
def test_coarse_to_fine_is_a_permutation_ends_first(count):
    order = coarse_to_fine(count)
    assert sorted(order) == list(range(count))
    if count >= 2:
        assert order[:2] == [0, count - 1]
    if count == 11:
        assert order[:5] == [0, 10, 5, 2, 7]


def _fake(cost_per_rollout: float, calls: list):
    """A decoder whose route set says which preference and K made it; its objectives improve with K."""

    def decode(prefs, k):
        calls.append((len(prefs), k))
        time.sleep(cost_per_rollout * len(prefs) * k)
        return [[[int(round(p[0] * 100)), k]] for p in prefs]

    def objectives(routes):
        return np.array([10.0 / routes[0][1], 10.0 / routes[0][1]])

    return decode, objectives


def test_everything_fits_a_long_limit_and_the_best_round_is_kept():
    calls = []
    decode, objectives = _fake(1e-5, calls)
    prefs = uniform_preferences(11)
    _, routes, _, stats = anytime_decode(decode, prefs, 20, 60.0, objectives)
    assert stats["preferences_decoded"] == 11 and stats["starts_rounds_done"] == "1,8,20"
    assert [r[0][1] for r in routes] == [20] * 11  # K = 20 solutions are the best of each preference
    assert [r[0][0] for r in routes] == [int(round(p[0] * 100)) for p in prefs]  # in preference order
    assert [size for size, _ in calls[:4]] == [1, 2, 4, 4]  # chunks double (11 = 1 + 2 + 4 + 4)
    assert stats["time_limit_overrun"] == 0.0


def test_a_short_limit_stops_before_a_chunk_that_would_not_fit():
    calls = []
    decode, objectives = _fake(0.02, calls)  # 20 ms per rollout
    begin = time.perf_counter()
    _, routes, _, stats = anytime_decode(decode, uniform_preferences(101), 50, 0.1, objectives)
    spent = time.perf_counter() - begin
    assert spent < 0.1 + 0.02  # no chunk started that was predicted to overrun
    assert 1 <= stats["preferences_decoded"] < 101 and stats["starts_rounds_done"] == "none"
    # a limit shorter than one rollout: the first rollout still runs (a front is never empty)
    _, routes, _, stats = anytime_decode(decode, uniform_preferences(101), 50, 1e-4, objectives)
    assert len(routes) == 1 and stats["time_limit_overrun"] > 0


def test_camo_time_limit_decodes_what_fits_and_checks_its_config():
    inst = uniform(20, 2, seed=3)
    quick = get_solver("camo", time_limit=1e-4, threads=1).solve(inst)
    assert quick.info["preferences_decoded"] == 1 and len(quick.points) == 1
    full = get_solver("camo", time_limit=600.0, threads=1).solve(inst)
    assert full.info["preferences_decoded"] == 101 and full.info["starts_rounds_done"] == "1,8,20"
    plain = get_solver("camo", threads=1).solve(inst)
    # K = 20 for every preference is one of the rounds: the anytime front is at least as good
    from momtsp_env import normalized_hv

    assert normalized_hv(full.points, (7.0, 6.0)) >= normalized_hv(plain.points, (7.0, 6.0)) - 1e-12
    with pytest.raises(ValueError, match="time_limit keeps each preference's best solution.*got 'union'"):
        get_solver("camo", time_limit=1.0, keep="union")
    with pytest.raises(ValueError, match="time_limit must be in"):
        get_solver("camo", time_limit=0.0)


def test_camo_ls_time_limit_searches_what_it_decoded():
    from momtsp_env import normalized_hv

    inst = uniform(20, 2, seed=4)
    ref = (7.0, 6.0)
    quick = get_solver("camo-ls", time_limit=1e-4, threads=1).solve(inst)
    assert quick.info["preferences_decoded"] == 1 and len(quick.points) >= 1
    full = get_solver("camo-ls", time_limit=600.0, threads=1).solve(inst)
    camo = get_solver("camo", time_limit=600.0, starts=1, threads=1).solve(inst)
    assert full.info["preferences_decoded"] == 101
    # its decoded solutions are CAMO's (K = 1), and the local search only adds: at least CAMO's HV
    assert normalized_hv(full.points, ref) >= normalized_hv(camo.points, ref) - 1e-12
