"""Rendering of a running episode, shared by the AEC and the parallel env (``render_mode``
"human": a matplotlib window; "rgb_array": an ``(H, W, 3)`` uint8 image)."""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np

from .instance import Instance
from .reset import GameHolder

__all__ = ["RenderMixin"]


class RenderMixin(GameHolder):
    """``render()`` and ``close()`` for an env with ``render_mode``, ``game``, ``instance``,
    ``metadata["render_fps"]``, ``current_objectives()`` and a ``_figure`` slot."""

    _figure: Any = None
    render_mode: str | None
    instance: Instance | None
    metadata: dict[str, Any]

    def current_objectives(self) -> np.ndarray:
        """(total, longest) distance travelled so far, ``(2,)``."""
        raise NotImplementedError

    def render(self) -> np.ndarray | None:
        """``"rgb_array"``: an ``(H, W, 3)`` uint8 image; ``"human"``: draw in a matplotlib window."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; pass render_mode to the env")
            return None
        from . import plotting as draw

        f = self.current_objectives()
        title = f"remaining {self.game.remaining}, f = ({f[0]:.3f}, {f[1]:.3f})"
        if self._figure is None:
            self._figure = draw.new_figure(interactive=self.render_mode == "human")
        if self.instance is None:
            raise ValueError("render() before reset(): call reset() first")
        draw.draw_state(self._figure, self.instance, self.game.routes, self.game.position, title)
        if self.render_mode == "rgb_array":
            return draw.figure_to_rgb(self._figure)
        draw.show(self._figure, 1.0 / self.metadata["render_fps"])
        return None

    def close(self) -> None:
        if self._figure is not None:
            from . import plotting as draw

            draw.close(self._figure)
            self._figure = None
