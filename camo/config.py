"""CAMO's hyperparameters (paper §V-A): the model's (:class:`CAMOConfig`) and training's
(:class:`TrainConfig`, with its curriculum :class:`Stage`), one dataclass each; and the table of
validation sets every run validates on."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import torch

__all__ = ["CAMOConfig", "TrainConfig", "Stage", "VALIDATION", "MODES", "FIRST_RULES", "check_fields"]

#: every validation set: (name, n, n_agents, seed); seeds apart from every standard test set
VALIDATION = (("N20A2", 20, 2, 7001), ("N50A3", 50, 3, 7002), ("N100A4", 100, 4, 7003))
#: training modes of :class:`TrainConfig`
MODES = ("reinforce", "self-improve")
#: start protocols of :class:`TrainConfig` (``first``)
FIRST_RULES = ("depot", "sample", "rotate")
#: the sets a run validates on when its stored config predates ``TrainConfig.val_sets``
_LEGACY_VAL_SETS = ("N20A2", "N50A3")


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
    final_norm: bool = False
    """an instance norm (over {preference} + nodes, as in the layers) after the last CA layer. The layers
    normalise their inputs (pre-norm), so without it the final embeddings' scale grows freely and the
    tanh-clipped scores saturate; False is the architecture of the models shipped before #39."""

    def __post_init__(self) -> None:
        for name in ("embed_dim", "n_heads", "ff_hidden", "n_layers"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"CAMOConfig.{name} must be a positive integer, got {value!r}")
        if self.embed_dim % self.n_heads:
            raise ValueError(f"CAMOConfig.embed_dim ({self.embed_dim}) must be divisible by n_heads ({self.n_heads})")
        if not self.clip > 0:
            raise ValueError(f"CAMOConfig.clip must be > 0, got {self.clip!r}")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> CAMOConfig:
        """Build from a checkpoint's dict; unknown keys are an error naming the valid ones."""
        return cls(**check_fields(cls, data))


@dataclass(frozen=True)
class Stage:
    """From ``epoch`` on, train on ``n ~ U{n_min..n_max}`` with ``starts`` rollouts (0 = n)."""

    epoch: int
    n_min: int
    n_max: int
    starts: int = 0


@dataclass(frozen=True)
class TrainConfig:
    """Training hyperparameters; defaults are the paper's (§V-A)."""

    epochs: int = 400
    """E, epochs."""
    instances_per_epoch: int = 100_000
    """N, instances per epoch (rounded up to whole batches)."""
    batch_size: int = 64
    """B, instances per step (over all processes)."""
    lr: float = 1e-4
    """Adam's learning rate."""
    weight_decay: float = 1e-6
    """Adam's weight decay."""
    grad_clip: float = 0.0
    """clip the gradient's global L2 norm to this before every optimiser step (RL4CO's trainer clips at
    1.0); 0 = no clipping (the loop of the models shipped before #39)."""
    n_min: int = 20
    """smallest node count (n ~ U{n_min..n_max} per step)."""
    n_max: int = 100
    """largest node count (n ~ U{n_min..n_max} per step)."""
    agents_min: int = 2
    """fewest agents (A ~ U{agents_min..agents_max} per step)."""
    agents_max: int = 4
    """most agents (A ~ U{agents_min..agents_max} per step)."""
    starts: int = 0
    """K, POMO rollouts per instance; 0 = n (the paper)."""
    first: str = "depot"
    """the start protocol: "depot" (the paper's: every rollout leaves the depot, agent 0's first target
    forced to K different targets); "sample" (every rollout leaves the depot, none forced: K free rollouts
    of one encoding, the baseline their mean; any agent count); "rotate" (the calibration's control against
    POMO, one agent only: each of the n + 1 nodes made the depot once, one free rollout from each, the
    baseline their mean)."""
    symmetries: int = 1
    """L, Sym-NCO's symmetric views (Kim, Park and Park, NeurIPS 2022): every instance of a step is decoded
    under the first L of the unit square's 8 dihedral transforms (:func:`camo.inference.dihedral`, the
    identity first), K rollouts each, and the REINFORCE baseline is the mean over all L x K rollouts of the
    instance; a step costs L encodings per instance. 1 = the paper's loop, bit for bit."""
    preference: tuple[float, float] | None = None
    """REINFORCE: one fixed preference (w_total, w_makespan) for every step, normalised to sum 1 (the
    calibration's makespan task: (0, 1)); None = a preference lam ~ U[0, 1]^2 per step (the paper)."""
    schedule: tuple[Stage, ...] = ()
    """optional curriculum overriding (n_min, n_max, starts) from a stage's epoch on."""
    max_rollouts: int = 2048
    """memory bound: instances x K rollouts per backward pass; a larger batch is decoded in chunks of
    instances whose gradients add up to the batch's (each instance keeps its own K-start baseline)."""
    seed: int = 0
    """seed of every random stream of the run (instances, preferences, actions, labels)."""
    amp: bool = True
    """bfloat16 autocast on CUDA (ignored on CPU)."""
    cpu_bf16: bool = False
    """bfloat16 autocast on CPU too: 1.38-1.42x per step on a CPU with AVX512-BF16 instructions, 0.12x on one
    without (``results/camo/step_profile*.md``); the gradient moves off float32's by 4e-3 to 7e-3 (relative L2),
    and its calibration curve stayed inside the float32 runs' (``results/camo/calibration.md``)."""
    val_instances: int = 10
    """instances per validation set (N20A2 and N50A3 drawn with seeds 7001/7002); 0 = no validation."""
    val_preferences: int = 101
    val_starts: int = 8
    val_sets: tuple[str, ...] = ("N20A2", "N50A3", "N100A4")
    """validation sets (names in ``VALIDATION``); ``best.pt`` is the epoch with the best mean HV over them."""
    save_every_s: float = 600.0
    """also checkpoint inside an epoch after this many seconds (resumes mid-epoch exactly)."""
    max_wall_s: float = 0.0
    """stop (after a checkpoint) once this run has trained this many seconds; 0 = no limit."""
    snapshot_every: int = 0
    """also keep the weights of every ``snapshot_every``-th epoch as ``snapshots/e{epoch:04d}.pt`` (the
    learning curves' checkpoints); 0 = none."""
    mode: str = "reinforce"
    """"reinforce": Algorithm 1 of the paper; "self-improve": cross-entropy on pseudo-labels (the
    model's best sample improved by the local search, :mod:`camo.pseudo_labels`), relabelled every
    epoch by the current model (:mod:`camo.self_improve`)."""
    labels_per_epoch: int = 1024
    """self-improve: instances labelled at the start of every epoch (rounded up to whole batches)."""
    label_rounds: int = 2
    """self-improve: an epoch's steps draw batches from the labels of its last ``label_rounds`` epochs."""
    label_samples: int = 16
    """self-improve: K sampled (and K greedy) rollouts per label before the local search."""
    label_ls_steps: int = 1000
    """self-improve: improving moves of the local search per label at most."""
    label_ls_neighbors: int = 10
    """self-improve: the local search's granular neighbourhood size."""
    rl_weight: float = 0.0
    """self-improve: weight of the REINFORCE loss added to the cross-entropy (0 = none)."""

    def __post_init__(self) -> None:
        for name in ("epochs", "instances_per_epoch", "batch_size", "n_min", "agents_min", "max_rollouts"):
            if getattr(self, name) < 1:
                raise ValueError(f"TrainConfig.{name} must be >= 1, got {getattr(self, name)}")
        known = [name for name, *_ in VALIDATION]
        if not self.val_sets or any(name not in known for name in self.val_sets):
            raise ValueError(f"TrainConfig.val_sets must be a non-empty subset of {known}, got {self.val_sets!r}")
        if self.n_max < self.n_min or self.agents_max < self.agents_min:
            raise ValueError(
                f"TrainConfig ranges must be non-empty: n {self.n_min}..{self.n_max}, "
                f"agents {self.agents_min}..{self.agents_max}"
            )
        if self.first not in FIRST_RULES:
            raise ValueError(f"TrainConfig.first must be one of {FIRST_RULES}, got {self.first!r}")
        if isinstance(self.symmetries, bool) or not isinstance(self.symmetries, int) or not 1 <= self.symmetries <= 8:
            raise ValueError(
                f"TrainConfig.symmetries is L, the dihedral views per instance: an integer 1..8 (1 = the paper's "
                f"loop), got {self.symmetries!r}"
            )
        if self.symmetries > 1 and self.first == "rotate":
            raise ValueError(
                "TrainConfig.symmetries > 1 needs first 'depot' or 'sample': 'rotate' already decodes every "
                f"node as the depot, got symmetries={self.symmetries}"
            )
        if self.first == "rotate" and (self.agents_max != 1 or self.mode != "reinforce"):
            raise ValueError(
                "TrainConfig.first='rotate' is the one-agent REINFORCE control (any node can be the "
                f"depot only when no agent is told apart): need agents 1..1 and mode 'reinforce', got "
                f"agents {self.agents_min}..{self.agents_max}, mode {self.mode!r}"
            )
        if self.preference is not None:
            from momtsp_env import normalize_preference

            object.__setattr__(self, "preference", tuple(float(v) for v in normalize_preference(self.preference)))
            if self.mode != "reinforce":
                raise ValueError(
                    f"TrainConfig.preference fixes REINFORCE's preference; mode {self.mode!r} takes "
                    "its labels' preferences"
                )
        if self.mode not in MODES:
            raise ValueError(f"TrainConfig.mode must be one of {MODES}, got {self.mode!r}")
        for name in ("labels_per_epoch", "label_rounds", "label_samples", "label_ls_neighbors"):
            if getattr(self, name) < 1:
                raise ValueError(f"TrainConfig.{name} must be >= 1, got {getattr(self, name)}")
        if not self.grad_clip >= 0:
            raise ValueError(f"TrainConfig.grad_clip must be >= 0 (0 = no clipping), got {self.grad_clip!r}")
        if self.snapshot_every < 0:
            raise ValueError(f"TrainConfig.snapshot_every must be >= 0, got {self.snapshot_every}")
        if self.label_ls_steps < 0 or not self.rl_weight >= 0:
            raise ValueError(
                f"TrainConfig needs label_ls_steps >= 0 and rl_weight >= 0, got {self.label_ls_steps}, {self.rl_weight}"
            )
        for stage in self.schedule:
            if not 1 <= stage.n_min <= stage.n_max or stage.starts < 0 or stage.epoch < 0:
                raise ValueError(f"bad schedule stage {stage}: need 0 <= epoch, 1 <= n_min <= n_max, starts >= 0")

    def stage(self, epoch: int) -> tuple[int, int, int]:
        """``(n_min, n_max, starts)`` in force at ``epoch``."""
        current = (self.n_min, self.n_max, self.starts)
        for stage in sorted(self.schedule, key=lambda s: s.epoch):
            if epoch >= stage.epoch:
                current = (stage.n_min, stage.n_max, stage.starts)
        return current

    def to_dict(self) -> dict:
        data = dataclasses.asdict(self)
        data["schedule"] = [dataclasses.asdict(s) for s in self.schedule]
        return data

    def autocast(self, device: torch.device) -> bool:
        """Whether a step on ``device`` runs under bfloat16 autocast (``amp`` on CUDA, ``cpu_bf16`` on CPU)."""
        return self.amp if device.type == "cuda" else self.cpu_bf16 and device.type == "cpu"

    @classmethod
    def from_dict(cls, data: dict) -> TrainConfig:
        """Build from a checkpoint's dict; unknown keys are an error naming the valid ones."""
        data = check_fields(cls, data)
        data["schedule"] = tuple(Stage(**s) for s in data.get("schedule", ()))
        data["val_sets"] = tuple(data.get("val_sets", _LEGACY_VAL_SETS))
        if data.get("preference") is not None:
            data["preference"] = tuple(data["preference"])
        return cls(**data)
