"""The torch device a user names (``"cpu"``, ``"cuda"``, ``"cuda:1"`` ...), checked once for training and inference."""

from __future__ import annotations

import torch

__all__ = ["torch_device"]


def torch_device(name: str | torch.device | None) -> torch.device:
    """``name`` as a ``torch.device`` (None: cuda when this torch sees one, else cpu); a ``ValueError`` naming
    the value and the rule for a name torch does not know or a CUDA device this torch build cannot see."""
    if name is None:
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        device = torch.device(name)
    except (RuntimeError, TypeError) as exc:
        raise ValueError(f"device {name!r} is not a torch device: give cpu, cuda or cuda:N ({exc})") from None
    if device.type == "cuda":
        count = torch.cuda.device_count() if torch.cuda.is_available() else 0
        if count == 0:
            raise ValueError(
                f"device {name!r}: this torch build sees no CUDA device (torch.cuda.is_available() is False); use cpu"
            )
        if device.index is not None and device.index >= count:
            raise ValueError(f"device {name!r}: this machine has {count} CUDA device(s), cuda:0..cuda:{count - 1}")
    elif device.type != "cpu":
        raise ValueError(f"device {name!r}: CAMO runs on cpu or cuda, got the {device.type!r} device type")
    return device
