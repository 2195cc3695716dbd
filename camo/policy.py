"""``CAMOPolicy``: CAMO acting inside the PettingZoo AEC env, one (agent, node) decision at a time;
``MOPARCOPolicy``: MO-PARCO acting inside the parallel env, every agent at once.

    env = momtsp_env.env(n_nodes=20, n_agents=2)
    env.reset(options={"instance": inst, "preference": (0.3, 0.7)})
    routes = CAMOPolicy(model).play(env)        # or, step by step:
    agent, node = policy.act(env.unwrapped)     # env.unwrapped.select_agent(agent); env.step(node)

It reads the env's instance, preference and game state (positions, lengths, visited nodes, the
routes so far) and takes the greedy choice, so it plays the same solution as batched greedy decoding
with one free rollout (:func:`camo.inference.decode_instances` with ``starts=1``): exactly in float64
(``model.double()``), up to float32 rounding of the lengths otherwise.
"""

from __future__ import annotations

import torch

from .checkpoint import policy_name
from .model import CAMOModel

__all__ = ["CAMOPolicy", "MOPARCOPolicy"]


class CAMOPolicy:
    """Greedy CAMO decisions for the AEC env; the encoding is cached per (instance, preference)."""

    POLICY = "camo"

    def __init__(self, model: CAMOModel) -> None:
        if policy_name(model.cfg) != self.POLICY:
            raise ValueError(
                f"{type(self).__name__} plays a {self.POLICY} model, got a {policy_name(model.cfg)} one "
                f"({type(model).__name__}); use {'MOPARCOPolicy' if self.POLICY == 'camo' else 'CAMOPolicy'}"
            )
        self.model = model.eval()
        self._key: tuple | None = None
        self._enc = None
        self._dtype = next(model.parameters()).dtype

    def _encoding(self, raw_env):
        key = (id(raw_env.instance), tuple(raw_env.preference))
        if key != self._key:
            coords = torch.tensor(raw_env.instance.coords, dtype=self._dtype)[None]
            pref = torch.as_tensor(raw_env.preference, dtype=self._dtype)[None]
            self._enc, self._coords, self._key = self.model.encode(coords, pref), coords, key
        return self._enc

    @torch.no_grad()
    def act(self, raw_env) -> tuple[str, int]:
        """``(agent name, node)``: the agent CAMO selects and the node it sends it to."""
        game = raw_env.game_or_raise("CAMOPolicy.act")
        if game.done:
            raise ValueError("CAMOPolicy.act needs a reset env whose episode is not over")
        enc = self._encoding(raw_env)
        nodes = enc.nodes[0]  # (N, d)
        pool = torch.stack([nodes[[0, *route]].max(dim=0).values for route in game.routes])[None, None]
        xy = self._coords[0, torch.as_tensor(game.position)]  # (A, 2)
        length = torch.as_tensor(game.lengths, dtype=self._dtype)
        keys = self.model.agent_keys(xy, length)[None, None]
        allowed = torch.as_tensor(game.unfinished)[None, None]
        agent = int(self.model.agent_logits(enc, pool, keys, allowed).argmax(dim=-1))
        here = torch.tensor([[int(game.position[agent])]])
        mask = torch.as_tensor(game.action_mask(agent).astype(bool))[None, None]
        node = int(self.model.node_logits(enc, here, length[agent].reshape(1, 1), mask).argmax(dim=-1))
        return raw_env.possible_agents[agent], node

    def play(self, env) -> list[list[int]]:
        """Play one whole episode of a reset ``env`` (wrapped or raw); returns its routes."""
        raw = env.unwrapped
        while not raw.game.done:
            agent, node = self.act(raw)
            raw.select_agent(agent)
            env.step(node)
        return [list(r) for r in raw.game.routes]


class MOPARCOPolicy(CAMOPolicy):
    """Greedy MO-PARCO decisions for the parallel env (``momtsp_env.parallel_env(conflict_rule="priority")``).

    Each step every unfinished agent takes its best node; the priorities handed to the env are the
    log-probabilities of those choices, so the env's conflict rule is PARCO's handler and the play
    equals batched greedy decoding with one rollout (``starts=1``), exactly in float64.
    """

    POLICY = "mo-parco"

    @torch.no_grad()
    def act(self, raw_env) -> tuple[dict[str, int], dict[str, float]]:
        """``(actions, priorities)`` by agent name for the next joint step."""
        game = raw_env.game_or_raise("MOPARCOPolicy.act")
        if game.done:
            raise ValueError("MOPARCOPolicy.act needs a reset env whose episode is not over")
        if raw_env.conflict_rule != "priority":
            raise ValueError(
                f"MO-PARCO's conflict handler needs conflict_rule='priority', the env has {raw_env.conflict_rule!r}"
            )
        enc = self._encoding(raw_env)
        n = raw_env.instance.n
        live = torch.as_tensor(game.unfinished)
        allowed = torch.as_tensor(game.masks().astype(bool))
        allowed[:, 0] |= ~live  # finished agents: a dummy 0, as in the batched decoding
        position = torch.as_tensor(game.position)[None, None]
        length = torch.as_tensor(game.lengths, dtype=self._dtype)[None, None]
        remaining = torch.tensor([[game.remaining / n]], dtype=self._dtype)
        scores = self.model.logits(enc, position, length, remaining, allowed[None, None])[0, 0]  # (A, N)
        choice = scores.argmax(dim=-1)
        logp = torch.log_softmax(scores, dim=-1).gather(-1, choice[:, None])[:, 0]
        names = raw_env.possible_agents
        live_agents = [a for a in range(len(names)) if not game.finished[a]]
        return ({names[a]: int(choice[a]) for a in live_agents}, {names[a]: float(logp[a]) for a in live_agents})

    def play(self, env) -> list[list[int]]:
        """Play one whole episode of a reset parallel ``env``; returns its routes."""
        raw = env.unwrapped
        while not raw.game.done:
            actions, priorities = self.act(raw)
            raw.set_priorities(priorities)
            env.step({**{a: 0 for a in raw.agents}, **actions})
        return [list(r) for r in raw.game.routes]
