"""The look the artefacts' figures share: a matplotlib figure without pyplot, and the HV-against-seconds panel."""

from __future__ import annotations

__all__ = ["figure", "hv_time_axes"]


def figure(width: float, height: float):
    """A matplotlib ``Figure`` of ``width`` x ``height`` inches at 110 dpi (no pyplot state)."""
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=110)


def hv_time_axes(ax, title: str, first: bool, legend: bool = True) -> None:
    """The look of an HV-against-seconds panel (log time axis; the HV label on the ``first`` panel only; its
    own legend unless ``legend`` is False)."""
    ax.set_xscale("log")
    ax.set_xlabel("seconds per instance (one core)")
    if first:
        ax.set_ylabel("mean normalized HV")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    if legend:
        ax.legend(fontsize=6)
