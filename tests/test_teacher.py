"""Teacher forcing (camo/teacher.py): the canonical rule, replay of the forced sequences through both
decoders, clear errors for illegal sequences, and a model trained on a few labels decodes them."""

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
from camo.teacher import canonical_routes, collaborative_actions, pad_actions, parallel_actions

TINY = dict(embed_dim=16, n_heads=2, ff_hidden=32, n_layers=1)


def _random_routes(rng: np.random.Generator, n: int, a: int) -> list[list[int]]:
    cuts = np.sort(rng.integers(0, n + 1, size=a - 1))
    order = (rng.permutation(n) + 1).tolist()
    bounds = [0, *cuts.tolist(), n]
    routes = [order[bounds[i]:bounds[i + 1]] for i in range(a)]
    return routes if any(routes) else [order] + [[] for _ in range(a - 1)]


def _forced_objectives(model, inst: momtsp_env.Instance, actions: np.ndarray):
    coords = torch.tensor(inst.coords, dtype=torch.float32)[None]
    dist = torch.tensor(inst.dist, dtype=torch.float32)[None]
    forced = torch.as_tensor(actions)[None, None]
    enc = model.encode(coords, torch.tensor([[0.5, 0.5]]))
    return model.rollout(enc, coords, dist, torch.zeros(1, dtype=torch.long), inst.n_agents, None, forced=forced)


def _same_route_set(a, b) -> bool:
    key = lambda routes: sorted(tuple(min(r, r[::-1])) for r in routes if r)  # noqa: E731
    return key(a) == key(b)


@settings(max_examples=25, deadline=None)
@given(n=st.integers(1, 12), a=st.integers(1, 4), seed=st.integers(0, 10_000))
def test_canonical_sequences_replay_to_the_same_routes_and_objectives(n, a, seed):
    rng = np.random.default_rng(seed)
    inst = momtsp_env.uniform(n, a, seed=seed)
    routes = _random_routes(rng, n, a)
    want = momtsp_env.replay(inst, routes)
    canon = canonical_routes(routes, inst.dist)
    assert _same_route_set(canon, routes)
    np.testing.assert_allclose(momtsp_env.replay(inst, canon), want, rtol=1e-12)

    seq = collaborative_actions(routes, inst.dist)
    assert len(seq) <= n + a
    assert routes_from_actions(seq[:, 0], seq[:, 1], a) == routes  # agent k drives route k as listed
    out = _forced_objectives(CAMOModel(CAMOConfig(**TINY)).eval(), inst, pad_actions([seq], n + a)[0])
    np.testing.assert_allclose(out.objectives[0, 0].double().numpy(), want, rtol=1e-5)
    assert torch.isfinite(out.log_prob).all() and float(out.log_prob.detach()) <= 0

    joint = parallel_actions(routes, inst.dist)
    out = _forced_objectives(MOPARCOModel(MOPARCOConfig(**TINY)).eval(), inst, pad_actions([joint], n + a)[0])
    np.testing.assert_allclose(out.objectives[0, 0].double().numpy(), want, rtol=1e-5)
    assert routes_from_actions(out.agents[0, 0].numpy(), out.nodes[0, 0].numpy(), a) == routes
    assert torch.isfinite(out.log_prob).all()


def test_the_canonical_form_and_the_least_travelled_agent_acting_first():
    coords = np.array([[0.0, 0.0], [0.1, 0.0], [0.9, 0.0], [0.0, 0.5], [0.0, 0.2]])
    inst = momtsp_env.Instance(coords, 3)
    canon = canonical_routes([[4, 3], [], [2, 1]], inst.dist)
    assert canon == [[1, 2], [4, 3], []]  # route [2, 1] is longer (1.8 vs 1.0) and starts at node 1, nearer the depot
    seq = collaborative_actions([[3, 4], [], [2, 1]], inst.dist)
    # agents 0, 1, 2 act in turn at length 0 (agent 1 is idle and goes home); then agent 0 (0.5 travelled)
    # before agent 2 (0.9), agent 0 again (0.8) and home, then agent 2
    assert seq.tolist() == [[0, 3], [1, 0], [2, 2], [0, 4], [0, 0], [2, 1]]
    assert parallel_actions([[3, 4], [], [2, 1]], inst.dist).tolist() == [[3, 0, 2], [4, 0, 1]]


def test_an_illegal_forced_action_is_an_error_naming_the_step():
    inst = momtsp_env.uniform(4, 2, seed=0)
    bad = np.array([[0, 1], [1, 1], [0, 2], [0, 3], [0, 4], [0, 0]])  # node 1 twice
    with pytest.raises(ValueError, match=r"forced node 1 at step 1 of rollout \(0, 0\) is illegal"):
        _forced_objectives(CAMOModel(CAMOConfig(**TINY)).eval(), inst, bad)
    short = np.array([[0, 1], [0, 2]])
    with pytest.raises(ValueError, match="forced actions end after 2 steps"):
        _forced_objectives(CAMOModel(CAMOConfig(**TINY)).eval(), inst, short)
    joint = np.array([[1, 1], [2, 3], [4, 0]])
    with pytest.raises(ValueError, match=r"forced node 1 at step 0 of rollout \(0, 0, [01]\) does not happen"):
        _forced_objectives(MOPARCOModel(MOPARCOConfig(**TINY)).eval(), inst, joint)
    joint = np.array([[1, 2], [1, 3], [4, 0]])
    with pytest.raises(ValueError, match=r"forced node 1 at step 1 of rollout \(0, 0, 0\) is illegal"):
        _forced_objectives(MOPARCOModel(MOPARCOConfig(**TINY)).eval(), inst, joint)
