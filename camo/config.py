"""CAMO's model hyperparameters (paper §V-A), one dataclass."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

__all__ = ["CAMOConfig", "check_fields"]


def check_fields(cls, data: dict) -> dict:
    """``data`` if every key is a field of dataclass ``cls``, else an error naming the valid ones."""
    valid = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(set(data) - set(valid))
    if unknown:
        raise ValueError(f"{cls.__name__} has no field(s) {unknown}; valid fields are {valid}")
    return dict(data)


@dataclass(frozen=True)
class CAMOConfig:
    """Architecture of the CAMO policy; defaults are the paper's."""

    embed_dim: int = 128
    """d_h, width of every embedding."""
    n_heads: int = 8
    """M, heads of the encoder's and the node-selection MHA (head dimension embed_dim / n_heads = 16)."""
    ff_hidden: int = 512
    """d_f, hidden width of every feed-forward block (encoder and decoder)."""
    n_layers: int = 6
    """L, conditional-attention layers of the encoder."""
    clip: float = 10.0
    """kappa, the tanh clipping of the agent- and node-selection scores."""
    gated_aggregation: bool = True
    """GA(X, Y) = X + sigmoid(U_g X - b_g) * Y after every sublayer; False = plain residual X + Y (ablation)."""
    conditional_attention: bool = True
    """FiLM of the node embeddings by the preference before the MHA; False = plain self-attention over
    {preference} + nodes with no FiLM (ablation)."""

    def __post_init__(self) -> None:
        for name in ("embed_dim", "n_heads", "ff_hidden", "n_layers"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"CAMOConfig.{name} must be a positive integer, got {value!r}")
        if self.embed_dim % self.n_heads:
            raise ValueError(
                f"CAMOConfig.embed_dim ({self.embed_dim}) must be divisible by n_heads ({self.n_heads})"
            )
        if not self.clip > 0:
            raise ValueError(f"CAMOConfig.clip must be > 0, got {self.clip!r}")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> CAMOConfig:
        """Build from a checkpoint's dict; unknown keys are an error naming the valid ones."""
        return cls(**check_fields(cls, data))
