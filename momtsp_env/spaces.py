"""How the envs present an observation: where the action mask lives, the Dict's key names, bounds.

Both envs (AEC and parallel) build the same flat float32 vector (:func:`observation_layout`) and
hand it out through an :class:`ObservationFormat`:

- ``mask_location="obs"`` (default): ``Dict({observation_key: Box, mask_key: Box(int8)})``;
  ``"info"``: the observation is the flat ``Box`` and the mask is ``infos[agent][mask_key]``
  (what SuperSuit's observation wrappers and many MARL clients need).
- ``observation_key`` / ``mask_key``: the Dict's names (RLlib's action-masking modules read
  ``"observations"`` and ``"action_mask"``).
- ``bounded=True``: finite bounds, for instances in the unit square (the project's generators;
  ``reset`` refuses others): coordinates, positions, flags and the preference in [0, 1], each
  agent's length in [0, (n+1) sqrt 2] (no tour of n+1 edges in the unit square is longer).
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium
import numpy as np

__all__ = ["MASK_LOCATIONS", "ObservationFormat", "observation_layout", "state_layout"]

MASK_LOCATIONS = ("obs", "info")


def observation_layout(n_nodes: int, n_agents: int) -> dict[str, slice]:
    """Slices of the flat ``observation`` vector, by field name, in order."""
    sizes = [
        ("coords", 2 * (n_nodes + 1)),
        ("visited", n_nodes + 1),
        ("position", 2 * n_agents),
        ("length", n_agents),
        ("finished", n_agents),
        ("self", n_agents),
        ("preference", 2),
    ]
    layout, start = {}, 0
    for name, size in sizes:
        layout[name] = slice(start, start + size)
        start += size
    return layout


def state_layout(n_nodes: int, n_agents: int) -> dict[str, slice]:
    """Slices of the global ``state()`` vector, by field name, in order: :func:`observation_layout` without
    the ``self`` one-hot (``coords``, ``visited``, ``position``, ``length``, ``finished``, ``preference``)."""
    layout, start = {}, 0
    for name, part in observation_layout(n_nodes, n_agents).items():
        if name != "self":
            size = part.stop - part.start
            layout[name] = slice(start, start + size)
            start += size
    return layout


@dataclass(frozen=True)
class ObservationFormat:
    """The observation space and values of an env of ``n_nodes`` nodes and ``n_agents`` agents."""

    n_nodes: int
    n_agents: int
    mask_location: str = "obs"
    observation_key: str = "observation"
    mask_key: str = "action_mask"
    bounded: bool = False

    def __post_init__(self) -> None:
        if self.mask_location not in MASK_LOCATIONS:
            raise ValueError(f"mask_location must be one of {MASK_LOCATIONS}, got {self.mask_location!r}")
        for name in ("observation_key", "mask_key"):
            if not isinstance(getattr(self, name), str) or not getattr(self, name):
                raise ValueError(f"{name} must be a non-empty string, got {getattr(self, name)!r}")
        if self.observation_key == self.mask_key:
            raise ValueError(f"observation_key and mask_key must differ, both are {self.mask_key!r}")

    @property
    def layout(self) -> dict[str, slice]:
        return observation_layout(self.n_nodes, self.n_agents)

    def vector_space(self) -> gymnasium.spaces.Box:
        size = self.layout["preference"].stop
        if not self.bounded:
            return gymnasium.spaces.Box(-np.inf, np.inf, (size,), np.float32)
        high = np.ones(size, dtype=np.float32)
        high[self.layout["length"]] = (self.n_nodes + 1) * np.sqrt(2.0)
        return gymnasium.spaces.Box(np.zeros(size, dtype=np.float32), high, (size,), np.float32)

    def state_space(self) -> gymnasium.spaces.Box:
        """The global state's Box (:meth:`state`): the observation vector's space without the ``self`` block."""
        vector, keep = self.vector_space(), self._state_index()
        return gymnasium.spaces.Box(vector.low[keep], vector.high[keep], (keep.size,), np.float32)

    def state(self, vector: np.ndarray) -> np.ndarray:
        """The global state of an observation ``vector`` (any agent's): every field but the ``self`` one-hot,
        for centralised critics (MAPPO's), float32 ``(3(n+1) + 4A + 2,)``."""
        return vector[self._state_index()]

    def _state_index(self) -> np.ndarray:
        own = self.layout["self"]
        return np.r_[0 : own.start, own.stop : self.layout["preference"].stop]

    def space(self) -> gymnasium.spaces.Space:
        vector = self.vector_space()
        if self.mask_location == "info":
            return vector
        mask = gymnasium.spaces.Box(0, 1, (self.n_nodes + 1,), np.int8)
        return gymnasium.spaces.Dict({self.observation_key: vector, self.mask_key: mask})

    def observation(self, vector: np.ndarray, mask: np.ndarray):
        """What an agent observes: the Dict, or (mask in infos) the flat vector."""
        if self.mask_location == "info":
            return vector
        return {self.observation_key: vector, self.mask_key: mask}

    def info(self, mask: np.ndarray) -> dict:
        """The entries an agent's info gets besides its objectives (the mask when it lives there)."""
        return {self.mask_key: mask} if self.mask_location == "info" else {}

    def check_situation(self, situation) -> None:
        """With ``bounded``: refuse robots outside the unit square or with more travelled than the bound."""
        if not self.bounded:
            return
        limit = (self.n_nodes + 1) * np.sqrt(2.0)
        if situation.point.min() < 0.0 or situation.point.max() > 1.0 or situation.travelled.max() > limit:
            raise ValueError(
                f"bounded=True assumes robots in the unit square with travelled <= (n+1) sqrt 2 = {limit:.4g}; "
                f"this situation has positions in [{situation.point.min():.3g}, {situation.point.max():.3g}] "
                f"and travelled up to {situation.travelled.max():.4g} (build the env with bounded=False)"
            )

    def check_instance(self, coords: np.ndarray) -> None:
        """With ``bounded``: refuse coordinates outside the unit square, which the bounds assume."""
        if self.bounded and (coords.min() < 0.0 or coords.max() > 1.0):
            raise ValueError(
                f"bounded=True assumes coordinates in the unit square; this instance spans "
                f"[{coords.min():.3g}, {coords.max():.3g}] (rescale it, or build the env with bounded=False)"
            )
