"""``front.html``: a self-contained page to explore a front -- click a point, see its routes.

The page draws with Plotly.js (its offline bundle from the ``plotly`` package, inlined: no network,
no CDN, no server; it opens from ``file://``). It shows the front in the file's units with the HV
reference point, the selected solution's routes on the site map (robots coloured, stop ids on hover,
each route's length; a re-plan's executed part grey and dashed, its new part coloured), a table of the
selected solution (per robot: stops, length) and a preference slider. The slider's picks are computed
here by :meth:`solvers.ParetoSet.pick` (the rule of ``pick.json``) for the 101 preferences
``(1 - s/100, s/100)``, so the page and ``pick.json`` cannot disagree.

Why Plotly: a well-kept library whose one JavaScript file draws zoomable scatter and line plots with
hover text and click events, and whose Python package ships that file (no download at run time);
bokeh's standalone pages need its server or a CDN for interaction callbacks written in Python, and
matplotlib's output is static. The cost is the bundle's size (about 4.8 MB per page).
"""

from __future__ import annotations

import html
import json
from pathlib import Path

import numpy as np

from momtsp_env import Site, Situation, normalize_preference
from solvers import ParetoSet

from experiments.plan_files import routes_document

__all__ = ["explorer_html", "page_data", "SLIDER_STEPS"]

#: slider positions: preference (1 - s / SLIDER_STEPS, s / SLIDER_STEPS) for s = 0 .. SLIDER_STEPS
SLIDER_STEPS = 100
_TEMPLATE = Path(__file__).with_name("explorer_page.html")


def _plotly_js() -> str:
    try:
        from plotly.offline import get_plotlyjs
    except ImportError as exc:  # a core dependency; a broken install says what to do
        raise ImportError("front.html needs plotly's offline bundle: pip install plotly") from exc
    return get_plotlyjs()


def _duplicates(site: Site) -> list[str]:
    """Lines naming the stops that share coordinates (drawn on top of each other)."""
    groups: dict[tuple[float, float], list[str]] = {}
    for name, (x, y) in zip(site.names, site.coords.tolist()):
        groups.setdefault((x, y), []).append(name)
    return [f"{', '.join(names)} share the point ({x:g}, {y:g})" for (x, y), names in groups.items() if len(names) > 1]


def page_data(
    front: ParetoSet,
    site: Site,
    ref: tuple[float, float] | None = None,
    preference=None,
    situation: Situation | None = None,
) -> dict:
    """What the page shows, in the file's units (JSON-able); ``front`` holds at least one solution
    (:func:`experiments.export.export_front` refuses an empty one)."""
    solutions = routes_document(front, site, situation)["solutions"]
    for sol, routes in zip(solutions, front.routes):
        for agent, route in zip(sol["agents"], routes):
            failed = bool(agent.get("failed", False))
            agent["ids"] = [0, *map(int, route)] + ([] if failed or not route else [0])
    picks = [front.pick((1 - s / SLIDER_STEPS, s / SLIDER_STEPS)) for s in range(SLIDER_STEPS + 1)]
    weights = normalize_preference(preference) if preference is not None else np.array([0.5, 0.5])
    start = int(round(weights[1] / weights.sum() * SLIDER_STEPS))
    return {
        "title": site.instance.name or Path(site.source).stem,
        "source": Path(site.source).name,  # the file's name only: a page travels, its author's folders need not
        "names": list(site.names),
        "coords": site.coords.tolist(),
        "n_agents": site.instance.n_agents,
        "ref": list(map(float, ref)) if ref is not None else None,
        "solutions": solutions,
        "picks": picks,
        "slider": start,
        "selected": front.pick(preference) if preference is not None else picks[start],
        "duplicates": _duplicates(site),
        "robots_at": None if situation is None else (situation.point * site.scale + site.origin).tolist(),
    }


def script_json(data: dict) -> str:
    """``data`` as JSON that is safe inside a ``<script>`` element: ``<``, ``>`` and ``&`` become ``\\u003c``,
    ``\\u003e``, ``\\u0026`` (they can only stand inside JSON strings, where the escapes read back the same), so
    no id can close the element or open an HTML comment (``<!--<script>`` would run the data script to the end
    of the document); ``json.dumps`` already writes U+2028/U+2029 as escapes."""
    text = json.dumps(data)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def explorer_html(
    front: ParetoSet,
    site: Site,
    ref: tuple[float, float] | None = None,
    preference=None,
    situation: Situation | None = None,
) -> bytes:
    """The page's bytes (UTF-8): the template with Plotly.js and :func:`page_data` inlined."""
    data = script_json(page_data(front, site, ref, preference, situation))
    page = _TEMPLATE.read_text(encoding="utf-8")
    page = page.replace("{{TITLE}}", html.escape(site.instance.name or "front"))
    # plain replace, not str.format: the bundle is full of braces; the data goes in last
    page = page.replace("/*{{PLOTLY}}*/", _plotly_js()).replace("/*{{DATA}}*/null", data)
    return page.encode("utf-8")
