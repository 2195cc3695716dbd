"""front.html, the front explorer: its data (no browser), then the page itself in headless Chromium."""

import json
from pathlib import Path

import numpy as np
import pytest

from experiments.explorer import SLIDER_STEPS, explorer_html, page_data
from experiments.export import export_front
from experiments.plan_files import routes_document
from experiments.scripts.explorer_shots import browser_missing, most_isolated, open_and_click
from momtsp_env import Site, Situation, load_site, uniform
from solvers import ParetoSet, get_solver

WHY = browser_missing()
needs_browser = pytest.mark.skipif(WHY is not None, reason=f"no headless browser: {WHY} (README: the browser test)")


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """A 12-target, 2-robot site (its own units) and a front of several solutions."""
    inst = uniform(12, 2, seed=7, name="small")
    front = get_solver("nsga2", n_gen=60, pop_size=30, progress=False).solve(inst, seed=0)
    assert len(front) >= 3
    return Site.of_instance(inst), front


def test_the_page_is_self_contained_and_its_slider_is_the_pick_rule(small):
    site, front = small
    page = explorer_html(front, site, (8.0, 6.0), (0.3, 0.7)).decode()
    template = (Path(explorer_html.__code__.co_filename).with_name("explorer_page.html")).read_text()
    assert "src=" not in template and "http" not in template  # nothing fetched: the bundle goes in inline
    assert len(page) > 1_000_000 and "/*{{PLOTLY}}*/" not in page and "/*{{DATA}}*/" not in page
    data = page_data(front, site, (8.0, 6.0), (0.3, 0.7))
    assert data["picks"] == [front.pick((1 - s / SLIDER_STEPS, s / SLIDER_STEPS)) for s in range(SLIDER_STEPS + 1)]
    assert data["selected"] == front.pick((0.3, 0.7)) and data["slider"] == 70
    routes = routes_document(front, site)["solutions"]
    for sol, want, raw in zip(data["solutions"], routes, front.routes):
        assert [a["stops"] for a in sol["agents"]] == [a["stops"] for a in want["agents"]]
        assert [a["ids"][1:-1] for a in sol["agents"] if a["ids"][1:]] == [list(r) for r in raw if r]


def test_bad_input_gives_a_clear_error_or_a_readable_page(small, tmp_path):
    site, front = small
    empty = ParetoSet(routes=[], points=np.zeros((0, 2)))
    with pytest.raises(ValueError, match="cannot export an empty front"):
        export_front(empty, site, tmp_path / "empty")
    assert not (tmp_path / "empty").exists() or not any((tmp_path / "empty").iterdir())
    one = ParetoSet(routes=front.routes[:1], points=front.points[:1])
    data = page_data(one, site)
    assert data["picks"] == [0] * (SLIDER_STEPS + 1)
    dup = tmp_path / "dup.csv"
    dup.write_text("id,x,y\ndock,0,0\na,1,1\nb,1,1\nc,2,0\n")
    twin = load_site(dup, n_agents=2)
    twin_front = get_solver("exact").solve(twin.instance)
    assert page_data(twin_front, twin)["duplicates"] == ["a, b share the point (1, 1)"]


@needs_browser
def test_a_click_on_the_front_draws_that_solutions_routes(small, tmp_path):
    site, front = small
    written = export_front(front, site, tmp_path / "out", (0.5, 0.5), ref=(8.0, 6.0))
    assert tmp_path / "out" / "front.html" in written
    routes = json.loads((tmp_path / "out" / "routes.json").read_text())["solutions"]
    initial = front.pick((0.5, 0.5))
    target = most_isolated(front.points, exclude=initial)  # a point no other marker overlaps
    state = open_and_click(tmp_path / "out" / "front.html", target, tmp_path / "shot.png")
    assert state["errors"] == [] and state["error"] == ""
    assert state["requests"] == [(tmp_path / "out" / "front.html").resolve().as_uri()]  # no network, no CDN
    assert state["points"] == len(front) and state["selected"] == str(target)
    want = routes[target]["agents"]
    assert [(r["agent"], r["stops"]) for r in state["table"]] == [(a["agent"], a["stops"]) for a in want]
    assert np.allclose([r["length"] for r in state["table"]], [a["length"] for a in want])
    drawn = {d["agent"]: d for d in state["drawn"]}
    for a in want:
        if len(a["stops"]) > 1:  # an idle robot draws nothing
            assert drawn[a["agent"]]["stops"] == a["stops"]
            assert drawn[a["agent"]]["length"] == pytest.approx(a["length"])
    assert (tmp_path / "shot.png").stat().st_size > 20_000
    # the slider picks by the rule of pick.json
    slid = open_and_click(tmp_path / "out" / "front.html", None, slider=100)
    assert slid["selected"] == str(front.pick((0.0, 1.0)))


@needs_browser
def test_one_point_and_a_re_plan_draw_readable_pages(small, tmp_path):
    site, front = small
    export_front(ParetoSet(routes=front.routes[:1], points=front.points[:1]), site, tmp_path / "one")
    one = open_and_click(tmp_path / "one" / "front.html", 0)
    assert one["errors"] == [] and one["points"] == 1 and one["selected"] == "0"
    first = front.routes[0]
    busy = next(k for k, r in enumerate(first) if len(r) >= 2)
    executed = [list(r[:1]) if k == busy else [] for k, r in enumerate(first)]
    planned = [list(r[1:]) if k == busy else list(r) for k, r in enumerate(first)]
    situation = Situation.of(site.instance, executed, planned=planned)
    replanned = get_solver("repair").solve(site.instance, situation=situation)
    export_front(replanned, site, tmp_path / "re", situation=situation)
    state = open_and_click(tmp_path / "re" / "front.html", 0)
    assert state["errors"] == []
    parts = {(d["agent"], d["part"]) for d in state["drawn"]}
    assert (busy, "new") in parts


HOSTILE = ("<!--<script>", "</script>", "\"quote' and `tick`", "line\u2028separator", "&amp;<b>", "x" * 10_000)


def _hostile_site(small):
    site, _ = small
    names = ("dock<!--", *HOSTILE, *(f"t{i}" for i in range(len(site.names) - 1 - len(HOSTILE))))
    return Site(site.instance, names, site.coords, site.scale, "/home/someone/private/folders/site.csv", site.origin)


def test_hostile_ids_cannot_break_out_of_the_data_script(small):
    site, front = _hostile_site(small), small[1]
    page = explorer_html(front, site).decode()
    line = page[page.index("const DATA = ") + len("const DATA = ") :]
    embedded = line[: line.index(";\n")]
    assert "<" not in embedded and ">" not in embedded and "&" not in embedded  # no comment, no closing tag
    data = json.loads(embedded)
    assert data == json.loads(json.dumps(page_data(front, site)))  # the escapes read back as the ids
    assert set(HOSTILE) <= set(data["names"]) and data["source"] == "site.csv"  # the file's name, not its folders


@needs_browser
def test_hostile_ids_draw_a_working_page(small, tmp_path):
    site, front = _hostile_site(small), small[1]
    export_front(front, site, tmp_path / "hostile")
    state = open_and_click(tmp_path / "hostile" / "front.html", 0)
    assert state["errors"] == [] and state["error"] == ""
    assert state["points"] == len(front) and state["selected"] == "0"
