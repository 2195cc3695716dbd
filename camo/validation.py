"""Validation of a model during training: greedy HV on the fixed validation sets
(:data:`camo.config.VALIDATION`, none of them a test set), and the model-selection score of ``best.pt``."""

from __future__ import annotations

import torch

from momtsp_env import REFERENCE_POINTS, generate_dataset, mean_normalized_hv, replay_many, uniform_preferences

from .config import VALIDATION, TrainConfig
from .inference import decode_instances

__all__ = ["validation_sets", "validate", "score"]


def score(row: dict) -> float:
    """Model-selection score of a log row: the mean validation HV over the validation sets."""
    values = [row[f"val_hv_{name}"] for name, *_ in VALIDATION if f"val_hv_{name}" in row]
    return sum(values) / len(values) if values else float("-inf")


def validation_sets(count: int, names: tuple[str, ...] = tuple(name for name, *_ in VALIDATION)) -> dict:
    """The fixed validation instances of the sets ``names``, e.g. ``{"N20A2": [...], ...}`` (seeds 7001-7003)."""
    return {
        name: generate_dataset(n, a, count, seed, name=f"val-{name}")
        for name, n, a, seed in VALIDATION
        if name in names
    }


def validate(model: torch.nn.Module, sets: dict, cfg: TrainConfig, device: torch.device) -> dict[str, float]:
    """Mean normalized HV of greedy CAMO (``val_starts`` starts) on each validation set."""
    prefs = uniform_preferences(cfg.val_preferences)
    result = {}
    for name, instances in sets.items():
        k = min(cfg.val_starts, instances[0].n)
        routes = decode_instances(model, instances, prefs, starts=k, device=device)
        fronts = [replay_many(inst, r) for inst, r in zip(instances, routes)]
        result[name] = float(mean_normalized_hv(fronts, REFERENCE_POINTS[name]))
    return result
