"""Batched CAMO inference: many instances x preferences x augmentations x starts, in chunks.

For each instance and preference the ``K`` starts are decoded greedily (``K = 1``: one free greedy
rollout; ``K > 1``: agent 0's first node forced to each of the ``K`` best-scored first nodes, all
``n`` when ``K = n``, as POMO). ``augment=True`` (CAMO-IA) decodes the 8 dihedral transforms of the
unit square as well; distances are unchanged by them, so all candidates share one instance.
``keep="best"`` keeps per preference the candidate of smallest Tchebycheff value (z* = 0) over
augmentations x starts (the PMOCO convention); ``keep="union"`` keeps every non-dominated
candidate; ``keep="best_view"`` is the CAMO paper's reading of IA ("solving 8 transformations of
each instance and reporting the solution with the best HV"): per augmentation its front (per
preference the best start), then the one augmentation whose front has the largest HV, all fronts
measured against one reference point (1.1 x the largest objective over every augmentation's
candidates). It is never better than "best" preference by preference, which picks across
augmentations. The kept route sets are what a solver returns; their objectives come from ``replay``.

Where the defaults come from: the paper states neither the number of preferences nor the starts.
101 uniform preferences for two objectives and K = n POMO starts (agent 0's first node forced to
every node) are the test settings of the PMOCO line of work (Lin et al. 2022, whose test scripts
decode ``n_sols = 101`` weights; POMO, Kwon et al. 2020, for the starts and the 8 augmentations).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from momtsp_env import Instance, Situation, hypervolume, non_dominated, normalize_preference, reference_point

from .model import CAMOModel
from .decoding import routes_from_actions
from .state import Start, start_of
from .tchebycheff import tchebycheff

__all__ = ["KEEP_MODES", "dihedral", "decode_instances", "decode_situation"]

KEEP_MODES = ("best", "union", "best_view")


def dihedral(coords: torch.Tensor) -> torch.Tensor:
    """The 8 symmetries of the unit square applied to ``coords: (..., N, 2)``; ``(8, ..., N, 2)``."""
    x, y = coords[..., 0], coords[..., 1]
    pairs = [(x, y), (y, x), (1 - x, y), (y, 1 - x), (x, 1 - y), (1 - y, x), (1 - x, 1 - y), (1 - y, 1 - x)]
    return torch.stack([torch.stack(p, dim=-1) for p in pairs])


def _check_batch(instances: Sequence[Instance]) -> tuple[int, int]:
    if len(instances) == 0:
        raise ValueError("decode_instances needs at least one instance")
    n, a = instances[0].n, instances[0].n_agents
    for inst in instances:
        if (inst.n, inst.n_agents) != (n, a):
            raise ValueError(
                f"instances of one call must share n and n_agents; got n={inst.n}, n_agents={inst.n_agents} "
                f"({inst.name!r}) beside n={n}, n_agents={a}"
            )
    return n, a


@torch.no_grad()
def decode_instances(
    model: CAMOModel,
    instances: Sequence[Instance],
    preferences: np.ndarray,
    *,
    starts: int = 0,
    augment: bool = False,
    keep: str = "best",
    max_rollouts: int = 2048,
    device: str | torch.device = "cpu",
    bf16: bool = False,
    on_chunk=None,
) -> list[list[list[list[int]]]]:
    """Decode every instance under every preference; returns per instance its kept route sets.

    Args:
        instances: instances with the same ``n`` and ``n_agents``.
        preferences: ``(P, 2)`` normalised preferences.
        starts: K, rollouts per (instance, preference, augmentation); 0 = ``n`` (as in the configs).
        max_rollouts: rows x K decoded at once; small chunks keep the per-step tensors in cache and
            bound the memory (results/camo/bench.txt has the measured speed and peak memory).
        bf16: run the network under bfloat16 autocast (fast on CPUs with AMX / AVX512-BF16 and on
            CUDA; the lengths and the choice per preference stay float32).
        on_chunk: optional callable ``on_chunk(rows_done)`` after each chunk.
    """
    n, n_agents = _check_batch(instances)
    k = n if starts == 0 else int(starts)
    if not 1 <= k <= n:
        raise ValueError(f"starts must be in 0..n={n} (0 = n), got {starts}")
    return _decode(
        model,
        np.stack([inst.coords for inst in instances]),
        np.stack([inst.dist for inst in instances]),
        n_agents,
        preferences,
        k,
        augment,
        keep,
        max_rollouts,
        device,
        bf16,
        on_chunk,
        None,
    )


@torch.no_grad()
def decode_situation(
    model: CAMOModel, situation: Situation, preferences: np.ndarray, *, starts: int = 0, **options
) -> list[list[list[int]]]:
    """Decode the rest of a plan part-way (``situation``, with targets left) under every preference,
    the decoder starting from its state (:func:`camo.state.start_of`: the model encodes the whole
    instance, visited targets and robots' positions as visited rows); returns the kept route sets as
    every robot's whole route (executed stops first). ``starts``: K, 0 = the number of targets left
    (POMO starts force the first move of the first robot in service); ``options``: ``augment``,
    ``keep``, ``max_rollouts``, ``device``, ``bf16``, ``on_chunk`` as :func:`decode_instances`."""
    left = int(situation.remaining.size)
    if left == 0:
        raise ValueError("the situation has no target left to decode")
    k = left if starts == 0 else int(starts)
    if not 1 <= k <= left:
        raise ValueError(f"starts must be in 0..{left} (0 = the {left} targets left), got {starts}")
    settings = {
        "augment": False,
        "keep": "best",
        "max_rollouts": 2048,
        "device": "cpu",
        "bf16": False,
        "on_chunk": None,
    }
    unknown = sorted(set(options) - set(settings))
    if unknown:
        raise TypeError(f"decode_situation got unknown options {unknown}; valid are {sorted(settings)}")
    settings.update(options)
    dtype = next(model.parameters()).dtype
    coords, dist, start = start_of(situation, dtype, settings["device"])
    kept = _decode(
        model,
        coords[None],
        dist[None],
        situation.instance.n_agents,
        preferences,
        k,
        settings["augment"],
        settings["keep"],
        settings["max_rollouts"],
        settings["device"],
        settings["bf16"],
        settings["on_chunk"],
        start,
    )[0]
    return [[list(done) + route for done, route in zip(situation.executed, routes)] for routes in kept]


def _decode(
    model,
    coords: np.ndarray,
    dist: np.ndarray,
    n_agents: int,
    preferences,
    k: int,
    augment: bool,
    keep: str,
    max_rollouts: int,
    device,
    bf16: bool,
    on_chunk,
    start: Start | None,
) -> list[list[list[list[int]]]]:
    """The chunked decoding of :func:`decode_instances` and :func:`decode_situation`: ``coords: (I, N, 2)``,
    ``dist: (I, N, N)``; route sets of the new stops per instance."""
    if keep not in KEEP_MODES:
        raise ValueError(f"keep must be one of {KEEP_MODES}, got {keep!r}")
    _check_preferences(preferences)
    model.eval()
    dtype = next(model.parameters()).dtype
    prefs = torch.as_tensor(np.asarray(preferences, dtype=np.float64), dtype=dtype, device=device)
    n_pref = prefs.shape[0]
    coords = torch.as_tensor(coords, dtype=dtype, device=device)
    dist = torch.as_tensor(dist, dtype=dtype, device=device)
    views = dihedral(coords) if augment else coords[None]  # (V, I, N, 2)
    n_view, n_inst = views.shape[0], coords.shape[0]
    total = n_inst * n_view * n_pref  # rows ordered (instance, view, preference)
    chunk = max(1, max_rollouts // k)
    objectives = np.empty((total, k, 2)) if keep == "union" else np.empty((total, 2))
    actions: list[np.ndarray] = []  # per chunk: (rows, K or 1, 2, T)
    for lo in range(0, total, chunk):
        rows = torch.arange(lo, min(total, lo + chunk), device=device)
        inst, view, pref = rows // (n_view * n_pref), (rows // n_pref) % n_view, prefs[rows % n_pref]
        with torch.autocast(torch.device(device).type, dtype=torch.bfloat16, enabled=bf16):
            out = _greedy(model, views[view, inst], dist, inst, pref, n_agents, k, start)
        obj, moves = _kept_candidates(out, pref, keep)
        objectives[lo : lo + len(rows)] = obj
        actions.append(moves)
        if on_chunk is not None:
            on_chunk(len(rows))
    return _kept_routes(objectives, actions, n_inst, n_view, n_pref, n_agents, keep, prefs.double().cpu().numpy())


def _check_preferences(preferences) -> None:
    preferences = np.asarray(preferences, dtype=np.float64)
    if preferences.ndim != 2 or preferences.shape[1] != 2 or len(preferences) == 0:
        raise ValueError(f"preferences must have shape (P, 2) with P >= 1, got {preferences.shape}")
    for i, row in enumerate(preferences):
        try:
            normalize_preference(row)
        except ValueError as exc:
            raise ValueError(f"preference row {i}: {exc}") from None


def _greedy(model, xy, dist, inst, pref, n_agents: int, k: int, start: Start | None = None):
    """Greedy rollouts of rows ``xy: (R, N, 2)`` under ``pref: (R, 2)``: one free (``k = 1``) or the ``k``
    best-scored first nodes of agent 0, or of a ``start``'s lead agent (POMO starts)."""
    enc = model.encode(xy, pref)
    first = model.first_node_scores(enc, xy, start).topk(k, dim=-1).indices + 1 if k > 1 else None
    return model.rollout(enc, xy, dist, inst, n_agents, first, start=start)


def _kept_candidates(out, pref, keep: str) -> tuple[np.ndarray, np.ndarray]:
    """Objectives and ``int16`` moves ``(R, K or 1, 2, T)`` of a chunk: every start (``union``) or each
    row's start of the smallest Tchebycheff value."""
    obj = out.objectives.double()  # (R, K, 2)
    moves = torch.stack([out.agents, out.nodes], dim=2)  # (R, K, 2, T)
    if keep != "union":
        pick = tchebycheff(obj, pref[:, None].double()).argmin(dim=-1)
        ar = torch.arange(len(obj), device=obj.device)
        obj, moves = obj[ar, pick], moves[ar, pick][:, None]
    return obj.cpu().numpy(), moves.to(torch.int16).cpu().numpy()


def _kept_routes(objectives, actions, n_inst, n_view, n_pref, n_agents, keep, prefs):
    width = max(a.shape[-1] for a in actions)
    moves = np.concatenate([np.pad(a, [(0, 0)] * 3 + [(0, width - a.shape[-1])]) for a in actions])
    per_inst = n_view * n_pref
    result = []
    for i in range(n_inst):
        block = slice(i * per_inst, (i + 1) * per_inst)
        if keep == "best_view":
            obj = objectives[block].reshape(n_view, n_pref, 2)
            ref = reference_point(obj.reshape(-1, 2), round_up=False)
            view = int(np.argmax([hypervolume(obj[v], ref) for v in range(n_view)]))
            chosen = [moves[block][view * n_pref + p, 0] for p in range(n_pref)]
        elif keep == "best":
            obj = objectives[block].reshape(n_view, n_pref, 2)
            tcheb = (obj * prefs[None]).max(axis=-1)  # (V, P)
            views = tcheb.argmin(axis=0)
            picks = views * n_pref + np.arange(n_pref)
            chosen = [moves[block][p, 0] for p in picks]
        else:
            obj = objectives[block].reshape(-1, 2)
            flat = moves[block].reshape(-1, 2, width)
            chosen = [flat[j] for j in non_dominated(obj)]
        result.append([routes_from_actions(m[0], m[1], n_agents) for m in chosen])
    return result
