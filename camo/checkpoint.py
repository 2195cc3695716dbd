"""CAMO checkpoints: one ``torch.save`` dict, written atomically, checked on load.

A checkpoint holds ``format``, ``policy`` ("camo" or "mo-parco"; "camo" when absent, as in files
written before MO-PARCO), ``model_config`` (the policy's config as a dict), ``model`` (state dict),
and for training runs also ``train_config``, ``optimizer``, ``progress`` (epoch, step, instances
seen, wall seconds, running sums of the epoch) and ``log`` (the per-epoch rows).
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import torch

from momtsp_env.atomic import atomic_write

from .config import CAMOConfig
from .model import CAMOModel

__all__ = [
    "FORMAT",
    "POLICIES",
    "CheckpointError",
    "save_checkpoint",
    "read_checkpoint",
    "load_weights",
    "load_model",
    "export_weights",
    "policy_name",
    "model_config",
    "build_model",
]

FORMAT = "momtsp-camo-1"
#: policy name -> (config class, model class), imported on demand
POLICIES = {
    "camo": ("camo.config:CAMOConfig", "camo.model:CAMOModel"),
    "mo-parco": ("camo.parco:MOPARCOConfig", "camo.parco:MOPARCOModel"),
}


def _load(spec: str):
    import importlib

    module, name = spec.split(":")
    return getattr(importlib.import_module(module), name)


def policy_name(config: CAMOConfig) -> str:
    """The policy a model config belongs to (its exact class decides)."""
    for name, (cfg_spec, _) in POLICIES.items():
        if type(config) is _load(cfg_spec):
            return name
    raise ValueError(f"no policy has the config class {type(config).__name__}")


def build_model(config: CAMOConfig) -> CAMOModel:
    """A new model of the policy of ``config``."""
    return _load(POLICIES[policy_name(config)][1])(config)


def model_config(data: dict) -> CAMOConfig:
    """The model config of a checkpoint dict, as its policy's config class."""
    policy = data.get("policy", "camo")
    if policy not in POLICIES:
        raise ValueError(f"unknown policy {policy!r}; known are {sorted(POLICIES)}")
    return _load(POLICIES[policy][0]).from_dict(data["model_config"])


class CheckpointError(ValueError):
    """A checkpoint file that can not be used: unreadable, another format, or the wrong shapes."""


def save_checkpoint(path: str | os.PathLike, data: dict) -> Path:
    """Write ``data`` (plus the format tag) to ``path`` atomically (the previous file stays whole
    until the new one is complete)."""
    buffer = io.BytesIO()
    torch.save({"format": FORMAT, **data}, buffer)
    return atomic_write(path, lambda f: f.write(buffer.getvalue()))


def read_checkpoint(path: str | os.PathLike) -> dict:
    """Read a checkpoint dict, checking its format tag and model config."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"CAMO checkpoint {path} does not exist")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many kinds for a corrupt or foreign file
        raise CheckpointError(f"{path}: not a readable CAMO checkpoint ({type(exc).__name__}: {exc})") from exc
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        found = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise CheckpointError(f"{path}: format is {found!r}, expected {FORMAT!r}")
    for key in ("model_config", "model"):
        if key not in data:
            raise CheckpointError(f"{path}: the entry {key!r} is missing")
    try:
        model_config(data)
    except (TypeError, ValueError) as exc:
        raise CheckpointError(f"{path}: bad model_config: {exc}") from exc
    return data


def load_weights(model: CAMOModel, state: dict, where: str) -> None:
    """Load ``state`` into ``model``, naming any missing, unexpected or mis-shaped tensor."""
    check_weights(model.state_dict(), state, where)
    model.load_state_dict(state)


def check_weights(own: dict, state: dict, where: str) -> None:
    """Raise :class:`CheckpointError` naming the first missing, unexpected, mis-shaped or non-finite tensor of
    ``state`` against a model's state dict ``own`` (whose tensors may be on the meta device: shapes only)."""
    missing = sorted(set(own) - set(state))
    unexpected = sorted(set(state) - set(own))
    if missing or unexpected:
        raise CheckpointError(
            f"{where}: weights do not fit the model: missing {missing[:5]}, unexpected {unexpected[:5]}"
        )
    for name, tensor in state.items():
        if tuple(tensor.shape) != tuple(own[name].shape):
            raise CheckpointError(
                f"{where}: weight {name!r} has shape {tuple(tensor.shape)}, the model's config needs {tuple(own[name].shape)}"
            )
        if tensor.is_floating_point() and not bool(torch.isfinite(tensor).all()):
            raise CheckpointError(f"{where}: weight {name!r} holds NaN or inf values (a diverged or damaged run)")


def load_model(path: str | os.PathLike, config: CAMOConfig | None = None, policy: str | None = None) -> CAMOModel:
    """The model stored at ``path``; ``config``, when given, must equal the stored one, and ``policy``
    ("camo" or "mo-parco"), when given, must be the stored model's."""
    data = read_checkpoint(path)
    stored = model_config(data)
    if policy is not None and policy_name(stored) != policy:
        raise CheckpointError(
            f"{path} holds a {policy_name(stored)} model, not a {policy} one: give a {policy} "
            f"checkpoint, or solve with the {policy_name(stored)} method"
        )
    if config is not None and config != stored:
        raise CheckpointError(f"{path}: stored model config {stored} differs from the requested {config}")
    with torch.device("meta"):  # shapes only: a config asking for a huge model allocates nothing before the check
        shell = build_model(stored)
    check_weights(shell.state_dict(), data["model"], str(path))
    model = build_model(stored)
    model.load_state_dict(data["model"])
    return model.eval()


def export_weights(source: str | os.PathLike, target: str | os.PathLike, card: dict | None = None) -> Path:
    """Write the model of training checkpoint ``source`` to ``target`` without the optimiser state.

    The exported file keeps ``model_config``, ``model``, the ``train_config`` and ``progress`` of the
    run and its ``log``, plus ``card`` (free facts for the model card: hardware, notes).
    """
    data = read_checkpoint(source)
    keep = {k: data[k] for k in ("policy", "model_config", "model", "train_config", "progress", "log") if k in data}
    return save_checkpoint(target, {**keep, "card": dict(card or {})})
