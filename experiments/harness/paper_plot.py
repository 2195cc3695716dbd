"""The paper's table beside ours as one picture: per instance set, every row's mean HV measured here (dot, with
its 95 % bootstrap interval, over the n instances the row measured) and the paper's HV for the same row where the
paper reports one (open diamond; the paper's own random instances, not ours, so a gap of a few thousandths is
within what instance sampling moves)."""

from __future__ import annotations

import math
from pathlib import Path

from experiments.harness.plots import figure
from momtsp_env.plotting import save_figure

__all__ = ["paper_beside_ours", "extremes_beside_paper"]


def paper_beside_ours(table: list[dict], path: Path, title: str) -> Path | None:
    """Draw ``table`` (the rows of :func:`experiments.harness.report.table_rows`: ``method``, ``set``, ``hv``,
    ``instances``, ``hv_ci_low`` / ``hv_ci_high`` and ``paper_hv`` where the paper has the row) into the PNG ``path``, one panel
    per set, rows sorted by our HV. Returns ``path``, or None (nothing written) when no row has a paper HV."""
    if not any(d.get("paper_hv") is not None for d in table):
        return None
    sets = list(dict.fromkeys(d["set"] for d in table))
    panels = {
        s: sorted((d for d in table if d["set"] == s and d.get("hv") is not None), key=lambda d: d["hv"]) for s in sets
    }
    ncols = min(3, len(sets))
    nrows = -(-len(sets) // ncols)
    height = max(2.2, 0.8 + 0.2 * max(len(rows) for rows in panels.values()))
    fig = figure(3.8 * ncols, height * nrows + 0.4)
    grid = fig.subplots(nrows, ncols, squeeze=False).ravel()
    axes = grid[: len(sets)]
    for ax in grid[len(sets) :]:
        ax.set_visible(False)
    for ax, (set_name, rows) in zip(axes, panels.items()):
        y = range(len(rows))
        ours = [d["hv"] for d in rows]
        low = [d["hv"] - _bound(d, "hv_ci_low") for d in rows]
        high = [_bound(d, "hv_ci_high") - d["hv"] for d in rows]
        ax.errorbar(
            ours,
            y,
            xerr=[low, high],
            fmt="o",
            ms=4,
            color="tab:blue",
            ecolor="tab:blue",
            elinewidth=1,
            label="ours (95 % CI)",
        )
        paper = [(d["paper_hv"], i) for i, d in enumerate(rows) if d.get("paper_hv") is not None]
        if paper:
            ax.plot([p for p, _ in paper], [i for _, i in paper], "D", ms=5, mfc="none", color="tab:red", label="paper")
        ax.set_yticks(list(y))
        ax.set_ylim(-0.6, len(rows) - 0.4)
        ax.set_yticklabels([f"{d['method']} (n={d['instances']})" for d in rows], fontsize=6)
        ax.set_title(set_name, fontsize=9)
        ax.set_xlabel("mean normalized HV", fontsize=8)
        ax.tick_params(axis="x", labelsize=7)
        ax.grid(axis="x", alpha=0.3)
    axes[0].legend(fontsize=6, loc="best")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


def _bound(d: dict, key: str) -> float:
    """The interval bound ``d[key]``, or the mean where the row has none (one instance: no interval)."""
    value = d.get(key)
    return d["hv"] if value is None or not math.isfinite(value) else value


def extremes_beside_paper(table: list[dict], methods: list[str], path: Path) -> Path | None:
    """Table III as a picture: per TSPLIB instance (``table``'s rows: ``instance`` and, per method, a dict with
    ``obj_sum`` / ``obj_max`` and ``paper_obj_sum`` / ``paper_obj_max``), our extreme over the paper's for each
    method the paper reports (below 1: ours is shorter), Obj.Sum and Obj.Max side by side. Returns ``path``, or
    None when no method has a paper number."""
    shown = [m for m in methods if any((r.get(m) or {}).get("paper_obj_sum") is not None for r in table)]
    if not shown:
        return None
    names = [r["instance"] for r in table]
    fig = figure(11.0, 3.4)
    axes = fig.subplots(1, 2)
    for ax, key, label in zip(axes, ("obj_sum", "obj_max"), ("Obj.Sum (min total length)", "Obj.Max (min makespan)")):
        for k, method in enumerate(shown):
            x, ratio = [], []
            for i, r in enumerate(table):
                cell = r.get(method) or {}
                ours, theirs = cell.get(key), cell.get(f"paper_{key}")
                if ours is not None and theirs:
                    x.append(i + (k - (len(shown) - 1) / 2) * 0.15)
                    ratio.append(ours / theirs)
            ax.plot(x, ratio, "o", ms=5, label=method)
        ax.axhline(1.0, color="0.4", lw=0.8, ls="--")
        ax.set_xticks(range(len(names)))
        ax.set_xticklabels(names, rotation=45, ha="right", fontsize=7)
        ax.set_ylabel("ours / the paper's", fontsize=8)
        ax.set_title(label, fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("Table III: our extremes over the paper's (below 1: ours shorter)", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)
