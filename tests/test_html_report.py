"""``index.html`` of ``rov-leaderboard --out`` in a real headless browser.

The page must work from the file system with no network: every table sorts by any
column, every image loads, the agent toggles hide their traces and the console stays
clean. Needs Debian's chromium and chromium-driver and selenium (``.ci/run`` installs
them); skipped, with the reason, only outside CI (``CI`` unset) when they are missing.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import re
from pathlib import Path

import pytest

from rov_gym.eval.charts import _Axis
from rov_gym.eval.colors import MIN_DISTANCE, PALETTE, agent_colors, rgb
from rov_gym.eval.plots import contour_levels

CONTROLLER = """
import numpy as np

class Stiff:
    def __init__(self, env, kp=4.0):
        self.kp = kp

    def reset(self):
        pass

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        u = float(np.clip(self.kp * (obs[12] - obs[0]) - obs[6] + 0.02, -1, 1))
        return np.array([u, u], np.float32), state
"""


def test_twenty_distinct_colours():
    assert len(set(PALETTE)) == 20
    closest = min(math.dist(rgb(a), rgb(b)) for a, b in itertools.combinations(PALETTE, 2))
    assert closest >= MIN_DISTANCE
    names = [f"agent{i}" for i in range(20)]
    assert len(set(agent_colors(names).values())) == 20


def test_log_ticks_are_plain_numbers_and_contours_round():
    ticks = [t for _, t in _Axis(0.0004, 0.03, 0, 100, log=True).ticks()]
    assert ticks == ["0.0005", "0.001", "0.002", "0.005", "0.01", "0.02"]
    assert contour_levels([0.2, 1.1]) == [0.1, 0.2, 0.5, 1, 2]


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> Path:
    """What ``rov-leaderboard --agents pd,FILE.py:Stiff?kp=4 --scenarios paper --out DIR
    --video VDIR`` writes, on a 12 s paper episode (rov_gym.eval.run: the same files)."""
    from rov_gym.eval.api import run
    from rov_gym.scenarios import get_scenario

    root = tmp_path_factory.mktemp("html")
    ctrl = root / "stiff.py"
    ctrl.write_text(CONTROLLER)
    try:
        import rov_gym.eval.video  # noqa: F401

        video = root / "video"
    except ImportError:
        video = None
    sc = get_scenario("paper").with_overrides(episode_duration=12.0)
    board = run(["pd", f"{ctrl}:Stiff?kp=4"], [sc], episodes=2, out=root / "out", video=video)
    assert not board.failures and len(board.summaries) == 2
    return root / "out" / "index.html"


def test_page_is_self_contained(report):
    page = report.read_text("utf-8")
    urls = re.findall(r'(?:src|href)="([^"]+)"', page)
    assert urls and not [u for u in urls if re.match(r"[a-z]+:", u)]  # relative only
    for u in urls:
        assert (report.parent / u).is_file(), u
    assert "http://" not in page.replace('xmlns="http://www.w3.org/2000/svg"', "")
    assert "https://" not in page
    assert page.count('<table class="board"') == 1 and "leaderboard.json" in urls
    # every file of the folder is linked
    files = {
        p.name
        for p in report.parent.iterdir()
        if p.name != "index.html" and not p.name.startswith(".")
    }  # the run marker
    assert files and files <= set(urls), files - set(urls)


def _browser_or_skip():
    from rov_gym.eval.browser import find_chromium

    try:
        import selenium  # noqa: F401
    except ImportError:
        selenium_ok = False
    else:
        selenium_ok = True
    if find_chromium() is None or not selenium_ok:
        if os.environ.get("CI"):
            pytest.fail("CI must run the browser test: apt-get install -y chromium "
                        "chromium-driver and pip install selenium (.ci/run does)")  # fmt: skip
        pytest.skip("no chromium/chromedriver or selenium here (CI installs them, .ci/run)")


def test_page_in_a_headless_browser(report):
    _browser_or_skip()
    from selenium.webdriver.common.by import By

    from rov_gym.eval.browser import chromium

    doc = json.loads((report.parent / "leaderboard.json").read_text())
    with chromium() as driver:
        driver.get(report.resolve().as_uri())
        # every image loads (the PNG plots and, with --video, the GIFs)
        images = driver.execute_script(
            "return Array.from(document.images).map(i => [i.getAttribute('src'),"
            " i.complete && i.naturalWidth > 0]);"
        )
        assert len(images) >= 2 and all(ok for _, ok in images), images
        if (report.parent.parent / "video").is_dir():
            assert any(src.endswith(".gif") for src, _ in images)

        # the story first: summary, verdict and profile within two screens of 1400 x 900
        driver.set_window_size(1400, 900)
        screen = driver.execute_script("return window.innerHeight")
        for sel in ("#task", "#verdict", "#profile"):
            top = driver.execute_script(
                f"return document.querySelector('{sel}').getBoundingClientRect().top"
            )
            assert top < 2 * screen, (sel, top, screen)
        assert "Stiff" in driver.find_element(By.CSS_SELECTOR, "#verdict").text
        # the scenario details open; then every column fits at 1,400 px
        driver.execute_script("document.querySelectorAll('details').forEach(d => d.open = true)")
        widths = driver.execute_script("return Array.from(document.querySelectorAll('.scroll'))"
                                       ".map(e => [e.scrollWidth, e.clientWidth])")  # fmt: skip
        assert widths and all(sw <= cw for sw, cw in widths), widths

        def agents() -> list[str]:
            rows = driver.find_elements(By.CSS_SELECTOR, "table.board tbody tr:not(.reference)")
            return [r.get_attribute("data-agent") for r in rows]

        ranked = [r["agent"] for r in doc["rows"]]
        assert agents() == ranked  # best first
        headers = driver.find_elements(By.CSS_SELECTOR, "table.board th")
        titles = [h.text for h in headers]
        col = titles.index("MSE pitch (deg²)")
        by_pitch = [r["agent"] for r in sorted(doc["rows"], key=lambda r: r["mse_pitch"])]
        assert by_pitch != ranked  # so that the click must reorder
        headers[col].click()
        assert agents() == by_pitch
        headers[col].click()
        assert agents() == by_pitch[::-1]
        headers[titles.index("agent")].click()
        assert agents() == sorted(ranked)
        # `early` sorts by the fraction of episodes, not by their count
        col = titles.index("early")
        cells = driver.find_elements(
            By.CSS_SELECTOR, f"table.board tbody tr:not(.reference) td:nth-child({col + 1})"
        )
        assert all(0.0 <= float(c.get_attribute("data-v")) <= 1.0 for c in cells)
        # the reference row stays first whatever the order
        first = driver.find_element(By.CSS_SELECTOR, "table.board tbody tr")
        assert first.get_attribute("data-agent") == "optimal"
        assert "not shipped" in first.text  # no bound for a 12 s paper episode
        # one axis rule for every bar chart
        titles_svg = [t.text for t in driver.find_elements(By.CSS_SELECTOR, "svg.chart text.title")
                      if t.text.startswith("task cost")]  # fmt: skip
        assert titles_svg and all("log axis" in t for t in titles_svg)
        # the toggle hides an agent's traces and the trace axes rescale to what is left
        box = driver.find_element(By.CSS_SELECTOR, "input.agent-toggle[data-agent='pd']")
        series = driver.find_elements(By.CSS_SELECTOR, "g.series[data-agent='pd']")
        assert len(series) == 4 and all(s.is_displayed() for s in series)
        # one line per agent in each panel: depth error, pitch, and each thruster on its own
        assert all(len(s.find_elements(By.TAG_NAME, "polyline")) == 1 for s in series)
        panels = driver.execute_script(
            "return Array.from(document.querySelectorAll('svg.trace')).map(s => ["
            "s.querySelector('text.title').textContent, s.dataset.share || '',"
            " Array.from(s.querySelectorAll('g.series')).map(g => [g.dataset.agent,"
            " g.querySelector('polyline').dataset.v])])"
        )
        thrust = {title.split(" (")[0]: (share, dict(lines)) for title, share, lines in panels
                  if title.startswith("thrust")}  # fmt: skip
        assert set(thrust) == {"thrust T3", "thrust T4"}
        agents_scored = {r["agent"] for r in doc["rows"]}
        for share, lines in thrust.values():
            assert share == "thrust" and set(lines) == agents_scored  # one axis for both
        # pd steers its pitch with the difference of the two: the lines differ
        assert thrust["thrust T3"][1]["pd"] != thrust["thrust T4"][1]["pd"]
        ticks = "return Array.from(document.querySelectorAll('svg.trace')[0].querySelectorAll('g.yticks text')).map(t => t.textContent)"
        before = driver.execute_script(ticks)
        domains = (
            "return ['svg.cost', 'svg.effort'].map(c => document.querySelector(c)).map("
            "s => [s.dataset.domain, s.dataset.ydomain || ''].join(' ').trim()"
            ".split(' ').map(Number))"
        )
        box.click()
        assert not any(s.is_displayed() for s in series)
        assert driver.execute_script(ticks) != before  # pd's larger error no longer sets it
        box.click()  # pd ticked again
        assert all(s.is_displayed() for s in series)

        # unticking an agent drops it from the cost and error-effort charts and their axes
        # span the agents left: the range the page draws for them from the start
        def expected(rows: list[dict]) -> tuple[list, list]:
            costs = [v for r in rows for v in [r["cost"], *r["cost_ci95"]]]
            xs = [v for r in rows for v in [r["rms_trim"], *r["rms_trim_ci95"]]]
            ys = [v for r in rows for v in [r["mse_z"], *r["mse_z_ci95"]]]
            return ([min(costs) / 1.5, max(costs) * 1.1],
                    [min(xs) / 1.6, max(xs) * 1.6, min(ys) / 2, max(ys) * 2])  # fmt: skip

        cost_all, effort_all = driver.execute_script(domains)
        assert [*cost_all, *effort_all] == pytest.approx(sum(expected(doc["rows"]), []), rel=1e-6)
        changed = set()
        for agent in agents_scored:
            toggle = driver.find_element(
                By.CSS_SELECTOR, f"input.agent-toggle[data-agent='{agent}']"
            )
            toggle.click()
            for sel in (f"svg.cost g.bar[data-agent='{agent}']",
                        f"svg.effort g.point[data-agent='{agent}']"):  # fmt: skip
                assert not driver.find_element(By.CSS_SELECTOR, sel).is_displayed(), sel
            cost, effort = driver.execute_script(domains)
            left = [r for r in doc["rows"] if r["agent"] != agent]
            assert [*cost, *effort] == pytest.approx(sum(expected(left), []), rel=1e-6), agent
            changed |= {"cost"} if cost != pytest.approx(cost_all, rel=1e-3) else set()
            changed |= {"effort"} if effort != pytest.approx(effort_all, rel=1e-3) else set()
            # the bars left are drawn inside the new axis, and the tick labels follow it
            bar = driver.execute_script(
                "var s=document.querySelector('svg.cost'), r=s.querySelector('g.bar:not(.hidden) rect');"
                "return [+r.getAttribute('x') + +r.getAttribute('width'), +s.dataset.right,"
                " Array.from(s.querySelectorAll('g.xticks text')).map(t => +t.textContent)]"
            )
            assert 0 < bar[0] <= bar[1] and bar[2]
            assert all(cost[0] * 0.999 <= t <= cost[1] * 1.001 for t in bar[2]), (bar, cost)
            toggle.click()  # ticked again: the agent is back and so are the axes
            assert sum(driver.execute_script(domains), []) == pytest.approx(
                [*cost_all, *effort_all], rel=1e-6
            )
        assert changed == {"cost", "effort"}  # some agent's departure rescaled each chart
        # the depth plot of a 12 s episode has no 14-34 s detail panel: one panel
        heights = driver.execute_script("return Array.from(document.images).filter(i => "
                                        "i.getAttribute('src').startsWith('depth_'))"
                                        ".map(i => i.naturalHeight)")  # fmt: skip
        assert heights and all(h < 600 for h in heights), heights
        errors = [e for e in driver.get_log("browser") if e["level"] in ("SEVERE", "WARNING")]
        assert errors == []


def test_large_figures_print_whole_like_the_others():
    from rov_gym.eval.report import fmt, fmt_ci

    # --batched's step_us printed "1194 [1.19e+03, 1.19e+03]" before
    assert fmt_ci(1194.2, (1190.4, 1199.0)) == "1194 [1190, 1199]"
    assert fmt(0.006517) == "0.006517" and fmt(12345.6) == "12346"
