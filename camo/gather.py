"""Row gathers of batched tables, shared by the encoder-decoders and their decoding loops."""

from __future__ import annotations

import torch
from torch import Tensor

__all__ = ["take_rows"]


def take_rows(table: Tensor, index: Tensor) -> Tensor:
    """``table[b, index[b, ...]]`` for ``table: (B, M, d)`` and ``index: (B, ...)`` int64; ``(B, ..., d)``.

    One flat ``index_select`` (several times faster on CPU than ``gather`` with an expanded index).
    """
    b, m, d = table.shape
    offset = (torch.arange(b, device=index.device) * m).view(b, *([1] * (index.dim() - 1)))
    return table.reshape(b * m, d).index_select(0, (index + offset).reshape(-1)).view(*index.shape, d)
