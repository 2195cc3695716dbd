"""Teacher forcing (camo/teacher.py): forced rollouts of both decoders replay to the labels' routes,
the sample's own order is kept, bad labels are clear errors."""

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
from camo.pseudo_labels import sample_times
from camo.teacher import check_route_set, lead_route_first, pad_actions, parallel_actions, sample_order_actions

TINY = dict(embed_dim=16, n_heads=2, ff_hidden=32, n_layers=1)


def _random_routes(rng: np.random.Generator, n: int, a: int) -> list[list[int]]:
    cuts = np.sort(rng.integers(0, n + 1, size=a - 1))
    order = (rng.permutation(n) + 1).tolist()
    bounds = [0, *cuts.tolist(), n]
    routes = [order[bounds[i] : bounds[i + 1]] for i in range(a)]
    return routes if any(routes) else [order] + [[] for _ in range(a - 1)]


def _forced(model, inst: momtsp_env.Instance, routes, visit=None, home=None):
    """A forced rollout of ``routes`` (the sample's times ``visit``/``home``: a plain order by default)."""
    visit = np.arange(inst.n + 1) if visit is None else visit
    home = np.full(inst.n_agents, 10**6) if home is None else home
    first, seq = model.teacher_actions(routes, visit, home)
    coords = torch.tensor(inst.coords, dtype=torch.float32)[None]
    dist = torch.tensor(inst.dist, dtype=torch.float32)[None]
    enc = model.encode(coords, torch.tensor([[0.5, 0.5]]))
    return model.rollout(
        enc,
        coords,
        dist,
        torch.zeros(1, dtype=torch.long),
        inst.n_agents,
        torch.tensor([[first]]),
        forced=torch.as_tensor(pad_actions([seq], inst.n + inst.n_agents))[None],
    )


@settings(max_examples=25, deadline=None)
@given(n=st.integers(1, 12), a=st.integers(1, 4), seed=st.integers(0, 10_000))
def test_forced_rollouts_replay_to_the_same_routes_and_objectives(n, a, seed):
    rng = np.random.default_rng(seed)
    inst = momtsp_env.uniform(n, a, seed=seed)
    routes = _random_routes(rng, n, a)
    want = momtsp_env.replay(inst, routes)
    lead, order = lead_route_first(routes)
    assert sorted(order) == list(range(a)) and [routes[k] for k in order] == lead
    visit, home = rng.permutation(n + 1), rng.integers(0, n + a, size=a)  # any times give a legal order
    torch.manual_seed(seed)
    for model in (CAMOModel(CAMOConfig(**TINY)).eval(), MOPARCOModel(MOPARCOConfig(**TINY)).eval()):
        out = _forced(model, inst, routes, visit, home)
        np.testing.assert_allclose(out.objectives[0, 0].double().numpy(), want, rtol=1e-5)
        assert routes_from_actions(out.agents[0, 0].numpy(), out.nodes[0, 0].numpy(), a) == lead
        assert torch.isfinite(out.log_prob).all() and float(out.log_prob.detach()) <= 0


def test_the_samples_own_sequence_is_kept_where_the_label_is_the_sample():
    torch.manual_seed(1)
    model = CAMOModel(CAMOConfig(**TINY)).eval()
    inst = momtsp_env.uniform(9, 3, seed=4)
    coords = torch.tensor(inst.coords, dtype=torch.float32)[None]
    dist = torch.tensor(inst.dist, dtype=torch.float32)[None]
    with torch.no_grad():
        enc = model.encode(coords, torch.tensor([[0.3, 0.7]]))
        sample = model.rollout(
            enc,
            coords,
            dist,
            torch.zeros(1, dtype=torch.long),
            3,
            torch.tensor([[5]]),
            uniforms=torch.rand(1, 1, 12, 2, generator=torch.Generator().manual_seed(0)),
        )
    agents, nodes = sample.agents[0, 0].numpy(), sample.nodes[0, 0].numpy()
    routes = routes_from_actions(agents, nodes, 3)
    if not routes[0]:
        pytest.skip("this sample left agent 0 idle")
    visit, home = sample_times(agents, nodes, 9, 3)
    first, seq = model.teacher_actions(routes, visit, home)
    end = int(np.flatnonzero(nodes > 0).max()) + 1
    assert first == 5 and seq.tolist() == np.stack([agents, nodes], axis=1)[1:end].tolist()


def test_a_moved_node_keeps_its_sample_time_and_an_agent_goes_home_after_its_last_stop():
    # the sample visited 1 (agent 0), 2 (agent 1), 3 (agent 0), 4 (agent 1); agent 1 went home at step 4, agent 0 at 5
    visit, home = np.array([0, 0, 1, 2, 3]), np.array([5, 4])
    # the local search moved node 4 to agent 0: agent 1 goes home after node 2 (not before step 4), agent 0 ends
    seq = sample_order_actions([[1, 3, 4], [2]], visit, home)
    assert seq.tolist() == [[0, 1], [1, 2], [0, 3], [0, 4]]  # agent 1's home (4) comes after node 4 (3)
    seq = sample_order_actions([[1, 3], [2, 4]], visit, np.array([1, 4]))  # agent 0 sent home early in the sample
    assert seq.tolist() == [[0, 1], [1, 2], [0, 3], [0, 0], [1, 4]]
    assert parallel_actions([[], [3, 4], [2]]).tolist() == [[3, 0, 2], [4, 0, 0]]  # empty route 0 swapped


def test_bad_forced_actions_are_errors_naming_the_step():
    inst = momtsp_env.uniform(4, 2, seed=0)
    coords = torch.tensor(inst.coords, dtype=torch.float32)[None]
    dist = torch.tensor(inst.dist, dtype=torch.float32)[None]
    torch.manual_seed(0)
    for model, seq, match in (
        (
            CAMOModel(CAMOConfig(**TINY)).eval(),
            [[0, 1], [1, 1], [0, 2], [0, 3], [0, 4]],
            r"forced node 1 at step 1 of rollout \(0, 0\) is illegal",
        ),
        (
            MOPARCOModel(MOPARCOConfig(**TINY)).eval(),
            [[1, 2], [1, 3], [4, 0]],
            r"forced node 1 at step 1 of rollout \(0, 0, 0\) is illegal",
        ),
        (
            MOPARCOModel(MOPARCOConfig(**TINY)).eval(),
            [[1, 1], [2, 3], [4, 0]],
            r"forced node 1 at step 0 of rollout \(0, 0, [01]\) does not happen",
        ),
        (CAMOModel(CAMOConfig(**TINY)).eval(), [[0, 1], [0, 2]], "forced actions end after 2 steps"),
    ):
        with pytest.raises(ValueError, match=match):
            model.rollout(
                model.encode(coords, torch.tensor([[0.5, 0.5]])),
                coords,
                dist,
                torch.zeros(1, dtype=torch.long),
                2,
                None,
                forced=torch.tensor(seq)[None, None],
            )
    with pytest.raises(ValueError, match="at least one node"):
        lead_route_first([[], []])
    with pytest.raises(ValueError, match=r"must visit each of the nodes 1..4 once, this one visits \[1, 1, 2, 3, 4\]"):
        check_route_set([[1, 2, 1], [3, 4]], 4)
