"""Validation of a model during training: greedy HV on the fixed validation sets
(:data:`camo.config.VALIDATION`, none of them a test set), and the model-selection score of ``best.pt``."""

from __future__ import annotations

import numpy as np
import torch

from momtsp_env import REFERENCE_POINTS, generate_dataset, normalized_hv, replay_many, uniform_preferences

from .config import VALIDATION, TrainConfig
from .inference import decode_instances

__all__ = ["validation_sets", "validate", "validate_instances", "score"]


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


def validate_instances(
    model: torch.nn.Module, sets: dict, cfg: TrainConfig, device: torch.device
) -> dict[str, np.ndarray]:
    """Normalized HV of greedy CAMO (``val_starts`` starts, ``val_preferences`` preferences) on each
    validation instance: ``{set name: (instances,)}``, in the order of ``sets[name]``."""
    prefs = uniform_preferences(cfg.val_preferences)
    result = {}
    for name, instances in sets.items():
        k = min(cfg.val_starts, instances[0].n)
        routes = decode_instances(model, instances, prefs, starts=k, device=device)
        ref = REFERENCE_POINTS[name]
        result[name] = np.array([normalized_hv(replay_many(inst, r), ref) for inst, r in zip(instances, routes)])
    return result


def validate(model: torch.nn.Module, sets: dict, cfg: TrainConfig, device: torch.device) -> dict[str, float]:
    """Mean normalized HV of greedy CAMO (``val_starts`` starts) on each validation set."""
    return {name: float(hv.mean()) for name, hv in validate_instances(model, sets, cfg, device).items()}
