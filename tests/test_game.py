"""The game rules of momtsp_env.game, on their own (the envs are thin shells around them)."""

import numpy as np
import pytest

from momtsp_env import Instance, uniform
from momtsp_env.game import CONFLICT_RULES, TURN_RULES, MomtspGame


def _line(n_agents=2):
    # depot at 0, nodes at 1, 2, 3 on a line
    return Instance(np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]]), n_agents)


def test_masks_and_the_last_agent_rule():
    game = MomtspGame(_line())
    assert game.masks().tolist() == [[1, 1, 1, 1], [1, 1, 1, 1]]
    game.apply(1, 0)  # agent 1 stays idle
    assert game.masks().tolist() == [[0, 1, 1, 1], [0, 0, 0, 0]]
    assert all(np.array_equal(game.masks()[a], game.action_mask(a)) for a in range(2))
    with pytest.raises(ValueError, match="last active agent and 3 nodes remain"):
        game.check_action(0, 0)
    with pytest.raises(ValueError, match="already returned"):
        game.check_action(1, 2)


def test_apply_reports_who_moved_and_the_last_node_sends_everyone_home():
    game = MomtspGame(_line(3))
    assert game.apply(0, 1) == [0]
    assert game.apply(1, 2) == [1]
    assert game.apply(2, 3) == [0, 1, 2]  # the last node: every unfinished agent returns
    assert game.done and game.routes == [[1], [2], [3]]
    np.testing.assert_allclose(game.lengths, [2.0, 4.0, 6.0])
    np.testing.assert_allclose(game.objectives(), [12.0, 6.0])


def test_check_action_names_the_rule():
    game = MomtspGame(_line())
    game.apply(0, 1)
    for action, message in (
        (1, "node 1 was already visited"),
        (7, "out of range"),
        (1.5, "must be an integer"),
        (True, "must be an integer"),
    ):
        with pytest.raises(ValueError, match=message):
            game.check_action(0, action)


@pytest.mark.parametrize("rule", TURN_RULES)
def test_turn_rules(rule):
    game = MomtspGame(_line(3), rule)
    game.apply(0, 3)  # agent 0 is now the longest
    following = game.next_agent(0)
    assert following == (1 if rule == "least_cost" else 1)
    game.apply(1, 1)
    assert game.next_agent(1) == (2 if rule == "least_cost" else 2)
    with pytest.raises(ValueError, match="turn_rule must be one of"):
        MomtspGame(_line(), "random")


def test_resolve_by_each_conflict_rule():
    inst = Instance(np.array([[0.0, 0.0], [1.0, 0.0], [0.2, 0.0]]), 2)
    for rule, expected in (("nearest", 1), ("lowest_index", 0), ("priority", 1)):
        game = MomtspGame(inst)
        game.apply(1, 2)  # agent 1 at (0.2, 0): nearer to node 1
        moves = game.resolve({0: 1, 1: 1}, rule, np.array([0.1, 0.9]))
        assert moves == {expected: 1}, rule
    assert set(CONFLICT_RULES) == {"nearest", "lowest_index", "priority"}


def test_resolve_keeps_the_play_feasible_and_apply_joint_visits_before_returns():
    game = MomtspGame(_line())
    assert game.resolve({0: 0, 1: 0}) == {1: 0}  # both would finish with nodes left: agent 0 stays
    game = MomtspGame(_line())
    game.apply(0, 1)
    game.apply(0, 2)
    moves = game.resolve({0: 3, 1: 0})  # the last node and a return in one step
    game.apply_joint(moves)
    assert game.done and game.routes == [[1, 2, 3], []]


def test_random_play_on_the_game_is_always_feasible():
    rng = np.random.default_rng(1)
    for _ in range(200):
        game = MomtspGame(uniform(int(rng.integers(1, 15)), int(rng.integers(1, 5)), seed=int(rng.integers(1000))))
        while not game.done:
            masks = game.masks()
            unfinished = np.flatnonzero(game.unfinished)
            agent = int(rng.choice(unfinished))
            legal = np.flatnonzero(masks[agent])
            assert legal.size, "an unfinished agent always has a legal action"
            game.apply(agent, int(rng.choice(legal)))
        assert sorted(v for r in game.routes for v in r) == list(range(1, game.instance.n + 1))
