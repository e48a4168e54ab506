"""The HTML report in a real browser: the system's chromium, driven by Playwright.

The page is the paper study's section (:func:`~nanostage.studies.paper.section.paper_section`,
two of its figures and its interactive traces) over a study made of short runs (the kept sine of
2.5 s, a 0.2 mm move, 0.05 s for the other grid points), so it renders in seconds; the layout, the
links, the figures and the plots are those of ``nanostage reproduce``. Checked at 1400 and
390 px wide (a desktop and a phone): every image decoded, every plotly plot drawn, no
console or page error, no internal link to a missing ``id``, and at 390 px the page no
wider than the window (tables scroll in their own box). Nothing is downloaded: Playwright
drives ``/usr/bin/chromium`` (Debian's package, which ``.ci/run`` installs as root); the
test skips, saying why, where it or Playwright is absent.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from nanostage.report.html import Section, write_page
from nanostage.sim import simulate
from nanostage.stage import Stage
from nanostage.studies.controllers import Controller, build_controller
from nanostage.studies.paper import figures as paper_figures
from nanostage.studies.paper.runs import RunOutcome, metric_start, paper_runs
from nanostage.studies.paper.section import paper_section
from nanostage.studies.paper.study import Reproduction
from nanostage.trajectory import point_to_point, sine

CANDIDATES = ("/usr/bin/chromium", "/usr/bin/chromium-browser", "/usr/bin/google-chrome")


def _chromium() -> str | None:
    env = os.environ.get("NANOSTAGE_CHROMIUM")
    for path in (env, *CANDIDATES, shutil.which("chromium")):
        if path and Path(path).is_file() and os.access(path, os.X_OK):
            return path
    return None


def _short_study() -> Reproduction:
    """The paper study's 27 runs, shortened: same structure, a fraction of the time."""
    stage = Stage.default()
    rate = stage.control_rate
    outcomes = []
    for spec in paper_runs():
        if spec.kind == "sine":
            # the kept sine needs its metric window (after 1 period): 1.25 periods
            duration = 1.25 / spec.frequency_hz if spec.keep else 0.05
            ref = sine(spec.amplitude_m, spec.frequency_hz, duration, rate)
            start = metric_start(spec) if spec.keep else 0.0
        else:
            ref = point_to_point(2e-4, 4e-4, 2e-3, 3e-4, rate, dwell=0.1, return_trip=True)
            start = 0.0
        pid, comp = build_controller(spec.controller, stage, 80.0)
        res = simulate(stage, ref, pid, comp, seed=0, metric_start=start)
        outcomes.append(
            RunOutcome(
                spec=spec,
                nrmse_percent=res.nrmse(start),
                rms_error_nm=res.rms_error(start) * 1e9,
                peak_error_nm=res.peak_error(start) * 1e9,
                stable=res.stable,
                reason=res.reason,
                limit_cycle=res.limit_cycle,
                tracking=res.tracking,
                result=res if spec.keep else None,
            )
        )
    pid, _ = build_controller(Controller.PID, stage, 80.0)
    from nanostage.compensators import ObserverConfig

    return Reproduction(
        outcomes=outcomes,
        stage=stage,
        plant=stage,
        pid=pid,
        config=ObserverConfig.paper(),
        adaptive=ObserverConfig.paper(True),
        bandwidth_hz=80.0,
        seed=0,
        wall_time_s=0.0,
    )


@pytest.fixture(scope="module")
def browser():
    chromium = _chromium()
    if chromium is None:
        pytest.skip(
            "no system chromium (/usr/bin/chromium): `apt-get install chromium` as root "
            "(.ci/run does)"
        )
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright not installed")
    with sync_api.sync_playwright() as p:
        # as root chromium refuses its sandbox; the page is our own local file
        b = p.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
        yield b
        b.close()


@pytest.fixture(scope="module")
def page_path(tmp_path_factory):
    out = tmp_path_factory.mktemp("browser")
    rep = _short_study()
    # two of the ten figures (drawing all ten takes ~10 s): a sine trace and Fig. 6
    sine_pid = next(o for o in rep.outcomes if o.result is not None and o.spec.kind == "sine")
    figures = {
        "fig04_sine_pid": paper_figures.fig_sine(sine_pid, 4, 50.0, out / "fig04_sine_pid.png"),
        "fig06_nrmse_pid": paper_figures.fig_nrmse(
            rep.sine_rows(), Controller.PID, 6, out / "fig06_nrmse_pid.png", 8.42
        ),
    }
    # the constant-R study's section is only its anchor here: the paper section links it
    other = Section("Constant R at speed", "<p>(not run in this test)</p>", anchor="constant-r")
    return write_page(out / "report.html", "nanostage report", [paper_section(rep, figures), other])


def _open(browser, path: Path, width: int):
    page = browser.new_page(viewport={"width": width, "height": 900})
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(path.as_uri())
    page.wait_for_load_state("load")
    return page, errors


@pytest.mark.parametrize("width", [1400, 390])
def test_report_renders_in_chromium(browser, page_path, width):
    page, errors = _open(browser, page_path, width)
    try:
        images = page.evaluate(
            "Array.from(document.images).map(i => [i.alt, i.complete, i.naturalWidth])"
        )
        assert len(images) == 2
        assert all(done and w > 0 for _, done, w in images), images
        # plotly draws an <svg class="main-svg"> into each plot's div
        page.wait_for_function(
            "Array.from(document.querySelectorAll('div.plot'))"
            ".every(d => d.querySelector('svg.main-svg'))",
            timeout=20_000,
        )
        n_plots = page.evaluate("document.querySelectorAll('div.plot').length")
        assert n_plots == 2  # the sine and the linear move
        missing = page.evaluate(
            "Array.from(document.querySelectorAll('a[href^=\"#\"]'))"
            ".map(a => a.getAttribute('href').slice(1))"
            ".filter(id => !document.getElementById(id))"
        )
        assert missing == []
        if width <= 400:
            scroll = page.evaluate("document.documentElement.scrollWidth")
            assert scroll <= width, f"page {scroll} px wide in a {width} px window"
            # the comparison table scrolls inside its own box instead
            box = page.evaluate(
                "(() => { const t = document.getElementById('comparison-table');"
                " return [t.parentElement.clientWidth, t.scrollWidth]; })()"
            )
            assert box[0] <= width
            _check_click_to_enlarge(page)
        assert errors == []
    finally:
        page.close()


def _check_click_to_enlarge(page) -> None:
    """A click on a figure shows it full size above the page; a click anywhere closes it."""
    name = "fig06_nrmse_pid"
    page.click(f"#{name} a.open")
    assert page.evaluate("location.hash") == f"#view-{name}"
    position = f"getComputedStyle(document.getElementById('view-{name}')).position"
    assert page.evaluate(position) == "fixed"
    img = f"document.querySelector('#{name} img')"
    shown = page.evaluate(f"{img}.getBoundingClientRect().width")
    natural = page.evaluate(f"{img}.naturalWidth")
    assert shown == pytest.approx(natural, abs=3)  # full size (+ border), wider than 390 px
    page.mouse.click(20, 880)  # anywhere: the close link covers the screen
    assert page.evaluate("location.hash") == f"#{name}"
    assert page.evaluate(position) == "static"
