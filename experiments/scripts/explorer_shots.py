"""Open exported ``front.html`` pages in headless Chromium, click a front point, read what the page
drew, and save screenshots (the README's pictures of the explorer).

    python -m experiments.scripts.explorer_shots [--out results/examples]

Exports four fronts -- the first N50A3 instance (NSGA-II), the shipped ``warehouse.csv`` (:mod:`momtsp_env.examples`) with 3
robots (CAMO-LS), and for the page's size and load time the first N100A4 (NSGA-II) and N1000A20
(CAMO-LS, 21 preferences) instances -- opens each page from ``file://``, clicks the front point farthest from its neighbours and writes
``front_N50A3.png`` and ``front_warehouse.png``, and every page's size and load time to
``explorer.md``. Needs Playwright (``pip install playwright``) and a Chromium binary: Debian's
``apt install chromium``, or any Chrome named by ``MOMTSP_CHROMIUM``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

__all__ = ["find_browser", "browser_missing", "open_and_click", "most_isolated"]

_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def find_browser() -> str | None:
    """A Chromium or Chrome binary: ``MOMTSP_CHROMIUM``, else the first of :data:`_NAMES` on the PATH."""
    named = os.environ.get("MOMTSP_CHROMIUM")
    if named:
        return named if Path(named).is_file() else None
    return next((path for name in _NAMES if (path := shutil.which(name))), None)


def most_isolated(points, exclude: int | None = None) -> int:
    """The front point farthest from its nearest neighbour (objectives scaled to [0, 1]): the one a
    click lands on unambiguously; never ``exclude``."""
    import numpy as np

    pts = np.asarray(points, dtype=float)
    span = np.where(np.ptp(pts, axis=0) > 0, np.ptp(pts, axis=0), 1.0)
    scaled = (pts - pts.min(axis=0)) / span
    gaps = np.linalg.norm(scaled[:, None] - scaled[None], axis=-1) + np.eye(len(pts)) * 1e9
    room = gaps.min(axis=1)
    if exclude is not None and len(pts) > 1:
        room[exclude] = -1.0
    return int(np.argmax(room))


def browser_missing() -> str | None:
    """Why no page can be opened here (None when Playwright and a browser are both found)."""
    import importlib.util

    if importlib.util.find_spec("playwright") is None:
        return "Playwright is not installed (pip install playwright)"
    if find_browser() is None:
        return "no Chromium found (apt install chromium, or set MOMTSP_CHROMIUM to a Chrome binary)"
    return None


def open_and_click(
    page_file: Path, click: int | None, screenshot: Path | None = None, slider: int | None = None
) -> dict:
    """Load ``page_file`` in headless Chromium; click front point ``click`` (its marker) and/or set the
    slider to ``slider``; return what the page shows: load seconds, the selected solution, the table
    (per robot: stops, length) and the routes drawn on the map (per robot: stops, length), and the
    page's errors and every URL it requested. Writes ``screenshot`` when given."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=find_browser(), args=["--no-sandbox"])
        try:
            page = browser.new_page(viewport={"width": 1200, "height": 960})
            errors: list[str] = []
            requests: list[str] = []
            page.on("request", lambda request: requests.append(request.url))
            page.on("pageerror", lambda exc: errors.append(str(exc)))
            page.on("console", lambda msg: errors.append(msg.text) if msg.type == "error" else None)
            start = time.perf_counter()
            page.goto(page_file.resolve().as_uri())
            page.wait_for_selector("body[data-ready='1'], #error:not(:empty)", timeout=60_000)
            load_s = time.perf_counter() - start
            if click is not None:
                page.locator("#front .scatterlayer .trace").first.locator(".points path").nth(click).click(force=True)
                page.wait_for_function(
                    f"document.getElementById('summary').dataset.solution === '{click}'", timeout=10_000
                )
            if slider is not None:
                page.locator("#preference").fill(str(slider))
                page.wait_for_timeout(200)
            table = page.evaluate("""() => [...document.querySelectorAll('#solution-table tbody tr')].map(r => ({
                agent: Number(r.dataset.agent), stops: r.querySelector('td.stops').textContent.split(' \\u2192 '),
                length: Number(r.querySelector('td.length').dataset.value)}))""")
            drawn = page.evaluate("""() => (document.getElementById('map').data || [])
                .filter(t => t.meta && t.meta.stops).map(t => ({agent: t.meta.agent, stops: t.meta.stops,
                length: t.meta.length, part: t.meta.part}))""")
            state = {
                "load_s": load_s,
                "errors": errors,
                "requests": requests,
                "table": table,
                "drawn": drawn,
                "selected": page.get_attribute("#summary", "data-solution"),
                "summary": page.text_content("#summary"),
                "error": page.text_content("#error"),
                "points": page.locator("#front .scatterlayer .trace").first.locator(".points path").count(),
            }
            if screenshot is not None:
                page.mouse.move(1, 1)  # off the plots: no hover label, no tool bar in the picture
                page.wait_for_timeout(300)
                screenshot.parent.mkdir(parents=True, exist_ok=True)
                page.screenshot(path=str(screenshot), full_page=True)
            return state
        finally:
            browser.close()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("results/examples"))
    args = parser.parse_args(argv)
    why = browser_missing()
    if why:
        raise SystemExit(f"cannot take the screenshots: {why}")
    from experiments.export import export_front
    from momtsp_env import REFERENCE_POINTS, Site, dataset, examples, load_site
    from momtsp_env.atomic import atomic_write
    from solvers import get_solver

    # (site, solver, its overrides, HV reference point, screenshot?)
    cases = {
        "N50A3": (Site.of_instance(dataset("N50A3", num=1)[0]), "nsga2", {}, REFERENCE_POINTS["N50A3"], True),
        "warehouse": (load_site(examples.path("warehouse.csv"), n_agents=3), "camo-ls", {}, None, True),
        "N100A4": (Site.of_instance(dataset("N100A4", num=1)[0]), "nsga2", {}, REFERENCE_POINTS["N100A4"], False),
        "N1000A20": (
            Site.of_instance(dataset("N1000A20", num=1)[0]),
            "camo-ls",
            {"n_preferences": 21},
            REFERENCE_POINTS["N1000A20"],
            False,
        ),
    }
    lines = [
        "# The front explorer (`front.html`) in headless Chromium",
        "",
        f"Made by `python -m experiments.scripts.explorer_shots`; Chromium `{find_browser()}`. Each page was opened "
        "from file:// and the front point farthest from its neighbours clicked.",
        "",
        "| site | solver | solutions | page size | load s | solution shown | screenshot |",
        "|---|---|---|---|---|---|---|",
    ]
    with tempfile.TemporaryDirectory() as tmp:
        for name, (site, solver, overrides, ref, keep) in cases.items():
            front = get_solver(solver, progress=False, **overrides).solve(site.instance, seed=0)
            folder = Path(tmp) / name
            export_front(front, site, folder, (0.5, 0.5), ref=ref)
            page = folder / "front.html"
            shot = args.out / f"front_{name}.png" if keep else None
            state = open_and_click(page, most_isolated(front.points, front.pick((0.5, 0.5))), shot)
            if state["errors"]:
                raise SystemExit(f"{name}: the page reported errors: {state['errors']}")
            lines.append(
                f"| {name} | {solver} | {len(front)} | {page.stat().st_size / 1e6:.2f} MB | {state['load_s']:.2f} | "
                f"{state['summary']} | {f'`{shot.name}`' if shot else ''} |"
            )
            print(lines[-1], flush=True)
    atomic_write(args.out / "explorer.md", lambda f: f.write(("\n".join(lines) + "\n").encode()))


if __name__ == "__main__":
    main()
