"""Screenshots of the documentation site in headless Chromium: the environment page, a solver page and the
reproduce page, as a newcomer sees them.

    sphinx-build -W --keep-going docs docs/_build/html
    python -m experiments.scripts.docs_shots [--html docs/_build/html] [--out results/docs]

Writes ``OUT/docs_environment.png``, ``OUT/docs_solver_moea.png``, ``OUT/docs_reproduce.png`` (the top 1,400 px
of each page at 1,280 px wide) and ``OUT/docs_reproduce_paper.png`` (the reproduce page's section of the paper's
tables beside ours, whole), and fails if a page logs an error or is missing.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from experiments.scripts.explorer_shots import browser_missing, find_browser

#: page (relative to the html folder) -> screenshot name
PAGES = {
    "environment.html": "docs_environment.png",
    "solvers/moea.html": "docs_solver_moea.png",
    "reproduce.html": "docs_reproduce.png",
    "reproduce.html#the-paper-s-tables-beside-ours": "docs_reproduce_paper.png",  # scrolled to that section
}


def shoot(html: Path, out: Path) -> list[Path]:
    """One screenshot per page of :data:`PAGES`; returns the files written."""
    from playwright.sync_api import sync_playwright

    why = browser_missing()
    if why:
        raise SystemExit(f"docs_shots: {why}")
    out.mkdir(parents=True, exist_ok=True)
    written = []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=find_browser(), args=["--no-sandbox"])
        try:
            for name, shot in PAGES.items():
                file_name, _, anchor = name.partition("#")
                page_file = html / file_name
                if not page_file.is_file():
                    raise SystemExit(f"docs_shots: {page_file} is missing: run sphinx-build first")
                page = browser.new_page(viewport={"width": 1280, "height": 1400})
                errors: list[str] = []
                page.on("pageerror", lambda exc: errors.append(str(exc)))
                page.goto(page_file.resolve().as_uri())
                page.wait_for_load_state("load")
                if errors:
                    raise SystemExit(f"docs_shots: {name} logged errors: {errors}")
                if anchor:  # that section alone, however long
                    page.locator(f"[id='{anchor}']").first.screenshot(path=str(out / shot))
                else:
                    page.screenshot(path=str(out / shot))
                written.append(out / shot)
                page.close()
        finally:
            browser.close()
    return written


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--html", type=Path, default=Path("docs/_build/html"))
    parser.add_argument("--out", type=Path, default=Path("results/docs"))
    args = parser.parse_args(argv)
    for path in shoot(args.html, args.out):
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
