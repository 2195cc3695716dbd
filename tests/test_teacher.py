"""Teacher forcing (camo/teacher.py): forced rollouts of both decoders replay to the labels' routes,
only node choices are imitated, bad labels are clear errors."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

import momtsp_env
from camo.config import CAMOConfig
from camo.model import CAMOModel
from camo.parco import MOPARCOConfig, MOPARCOModel
from camo.decoding import routes_from_actions
from camo.teacher import lead_route_first, route_table

TINY = dict(embed_dim=16, n_heads=2, ff_hidden=32, n_layers=1)


def _random_routes(rng: np.random.Generator, n: int, a: int) -> list[list[int]]:
    cuts = np.sort(rng.integers(0, n + 1, size=a - 1))
    order = (rng.permutation(n) + 1).tolist()
    bounds = [0, *cuts.tolist(), n]
    routes = [order[bounds[i]:bounds[i + 1]] for i in range(a)]
    return routes if any(routes) else [order] + [[] for _ in range(a - 1)]


def _forced(model, inst: momtsp_env.Instance, routes, first: bool = True):
    coords = torch.tensor(inst.coords, dtype=torch.float32)[None]
    dist = torch.tensor(inst.dist, dtype=torch.float32)[None]
    table = torch.as_tensor(route_table([routes], inst.n))[:, None]
    enc = model.encode(coords, torch.tensor([[0.5, 0.5]]))
    return model.rollout(enc, coords, dist, torch.zeros(1, dtype=torch.long), inst.n_agents,
                         table[:, :, 0, 0] if first else None, forced=table)


@settings(max_examples=25, deadline=None)
@given(n=st.integers(1, 12), a=st.integers(1, 4), seed=st.integers(0, 10_000), first=st.booleans())
def test_forced_rollouts_replay_to_the_same_routes_and_objectives(n, a, seed, first):
    rng = np.random.default_rng(seed)
    inst = momtsp_env.uniform(n, a, seed=seed)
    routes = _random_routes(rng, n, a)
    want = momtsp_env.replay(inst, routes)
    lead = lead_route_first(routes)
    assert lead[1:] == routes[1:] or not routes[0]  # only an empty route 0 moves
    torch.manual_seed(seed)
    for model in (CAMOModel(CAMOConfig(**TINY)).eval(), MOPARCOModel(MOPARCOConfig(**TINY)).eval()):
        out = _forced(model, inst, routes, first)
        np.testing.assert_allclose(out.objectives[0, 0].double().numpy(), want, rtol=1e-5)
        assert routes_from_actions(out.agents[0, 0].numpy(), out.nodes[0, 0].numpy(), a) == lead
        assert torch.isfinite(out.log_prob).all() and float(out.log_prob.detach()) <= 0


def test_the_least_travelled_agent_acts_and_the_first_stop_is_the_start():
    inst = momtsp_env.uniform(7, 3, seed=2)
    routes = [[3, 1], [5, 7, 2], [4, 6]]
    torch.manual_seed(0)
    model = CAMOModel(CAMOConfig(**TINY)).eval()
    with_start, without = _forced(model, inst, routes), _forced(model, inst, routes, first=False)
    assert float(with_start.log_prob.detach()) > float(without.log_prob.detach())  # the start's node is not counted
    agents, nodes = with_start.agents[0, 0].tolist(), with_start.nodes[0, 0].tolist()
    length, position, done = np.zeros(3), [0, 0, 0], [False] * 3
    for k, (agent, node) in enumerate(zip(agents, nodes)):
        if k:  # after the forced start, always the unfinished agent that has travelled least
            assert agent == min((i for i in range(3) if not done[i]), key=lambda i: (length[i], i))
        length[agent] += inst.dist[position[agent], node]
        position[agent], done[agent] = node, node == 0
    assert agents[:3] == [0, 1, 2] and nodes[:3] == [3, 5, 4]


def test_bad_forced_routes_are_errors_naming_the_step():
    inst = momtsp_env.uniform(4, 2, seed=0)
    torch.manual_seed(0)
    coords = torch.tensor(inst.coords, dtype=torch.float32)[None]
    dist = torch.tensor(inst.dist, dtype=torch.float32)[None]
    for model, table in ((CAMOModel(CAMOConfig(**TINY)).eval(), [[[1, 1, 2, 3, 4]]]),
                         (MOPARCOModel(MOPARCOConfig(**TINY)).eval(), [[[1, 1], [2, 3]]])):
        with pytest.raises(ValueError, match=r"forced node 1 at step 1 of rollout \(0, 0.*\) is illegal"):
            a = len(table[0])
            model.rollout(model.encode(coords, torch.tensor([[0.5, 0.5]])), coords, dist,
                          torch.zeros(1, dtype=torch.long), a, None, forced=torch.tensor(table)[None])
        with pytest.raises(ValueError, match="first_nodes must be the first stops of route 0"):
            coords = torch.tensor(inst.coords, dtype=torch.float32)[None]
            table = torch.as_tensor(route_table([[[1, 2], [3, 4]]], 4))[:, None]
            model.rollout(model.encode(coords, torch.tensor([[0.5, 0.5]])), coords,
                          torch.tensor(inst.dist, dtype=torch.float32)[None], torch.zeros(1, dtype=torch.long), 2,
                          torch.tensor([[3]]), forced=table)
    with pytest.raises(ValueError, match="at least one node"):
        lead_route_first([[], []])
    with pytest.raises(ValueError, match=r"must visit each of the nodes 1..4 once, visits \[1, 1, 2, 3, 4\]"):
        route_table([[[1, 2, 1], [3, 4]]], 4)
