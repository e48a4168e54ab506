"""Figures and HTML report of ``nanostage reproduce``; the verdict rules of the comparison.

The study runs once (``run_paper(workers=1)``, ~2 s). The figures are drawn with the
closed-loop kernel replaced by a function that fails, which proves that plotting never
simulates. The verdict rules are checked on the study and on synthetic rows built to hit
each verdict; the expected verdicts follow from the rules documented in
:mod:`nanostage.studies.paper.comparison` (factor 1.5 / 3 for numbers, all / at least half
of the cases for claims), not from the study's numbers.
"""

from __future__ import annotations

import base64
import itertools
import json
import math
import re
import struct
from html.parser import HTMLParser

import matplotlib.pyplot as plt
import numpy as np
import pytest
from numpydoc.validate import validate

import nanostage
from nanostage.report.html import Section, write_page
from nanostage.studies import Controller
from nanostage.studies.paper import comparison, run_paper
from nanostage.studies.paper import data as paper
from nanostage.studies.paper.comparison import (
    NOT_EVALUATED,
    NOT_REPRODUCED,
    PARTLY,
    REPRODUCED,
    ROW_KEYS,
    comparison_rows,
    share_verdict,
    value_verdict,
)
from nanostage.studies.paper.data import PAPER_RESULTS, PaperResult
from nanostage.studies.paper.figures import CAPTIONS, FIGURE_NAMES, save_paper_figures
from nanostage.studies.paper.section import paper_section

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
VERDICTS = {REPRODUCED, PARTLY, NOT_REPRODUCED, NOT_EVALUATED}


# -- fixtures ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def rep():
    return run_paper(workers=1)


@pytest.fixture(scope="module")
def drawn(rep, tmp_path_factory):
    """The figures, drawn while any closed-loop simulation would raise."""
    out = tmp_path_factory.mktemp("figures")

    def no_simulation(*args, **kwargs):
        raise AssertionError("a figure function ran a simulation")

    before = plt.get_fignums()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("nanostage.sim._loop.closed_loop", no_simulation)
        figures = save_paper_figures(rep, out / "figs")
    return figures, before, plt.get_fignums(), out


@pytest.fixture(scope="module")
def report(rep, drawn):
    figures, *_, out = drawn
    notes = Section.from_text("Notes", ["Calibration: <script>alert(1)</script> & friends"])
    # the constant-R study's section, as the paper section's links expect it
    extra = Section(
        "Constant R <at speed>", '<p id="extra-body">extra &amp; raw</p>', anchor="constant-r"
    )
    sections = [paper_section(rep, figures), notes, extra]
    meta = f"nanostage {nanostage.__version__}"
    path = write_page(out / "report.html", "nanostage report", sections, meta=meta)
    return path, path.read_text(encoding="utf-8")


class _Tables(HTMLParser):
    """Body rows of every ``<table id=...>``: table id -> list of rows of cell texts."""

    def __init__(self):
        super().__init__()
        self.tables: dict[str, list[list[str]]] = {}
        self._table = None
        self._in_body = False
        self._row = None
        self._cell = None

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self._table = dict(attrs).get("id")
            self.tables[self._table] = []
        elif tag == "tbody":
            self._in_body = True
        elif tag == "tr" and self._in_body:
            self._row = []
        elif tag == "td" and self._row is not None:
            self._cell = []

    def handle_endtag(self, tag):
        if tag == "td" and self._cell is not None:
            self._row.append("".join(self._cell))
            self._cell = None
        elif tag == "tr" and self._row is not None:
            self.tables[self._table].append(self._row)
            self._row = None
        elif tag == "tbody":
            self._in_body = False

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def _tables(text: str) -> dict[str, list[list[str]]]:
    parser = _Tables()
    parser.feed(text)
    return parser.tables


# -- figures -----------------------------------------------------------------------------
def test_every_paper_figure_is_written_as_a_png(drawn):
    figures, *_ = drawn
    assert list(figures) == list(FIGURE_NAMES)
    assert len(figures) == 10  # Figs. 3 to 10 of the paper and two friction figures
    for name, path in figures.items():
        assert path.name == f"{name}.png"
        data = path.read_bytes()
        assert data[:8] == PNG_SIGNATURE, name
        # IHDR: width and height, big-endian, right after the chunk header
        width, height = struct.unpack(">II", data[16:24])
        assert 500 <= width <= 2000 and 300 <= height <= 1200, (name, width, height)
        assert 10_000 < len(data) < 1_000_000, (name, len(data))
        pixels = plt.imread(path)
        assert pixels.shape[:2] == (height, width)
        assert float(pixels[..., :3].std()) > 0.05, f"{name} looks blank"


def test_figures_are_not_left_open_in_pyplot(drawn):
    _, before, after, _ = drawn
    assert after == before


def test_every_figure_has_a_caption(drawn):
    figures, *_ = drawn
    assert set(figures) == set(CAPTIONS)
    assert all(len(CAPTIONS[n]) > 20 for n in figures)


# -- HTML --------------------------------------------------------------------------------
def test_report_is_self_contained(report, drawn):
    figures, *_ = drawn
    path, text = report
    assert text.startswith("<!DOCTYPE html>")
    assert 'src="http' not in text and "src='http" not in text
    assert "<link" not in text and "@import" not in text
    # scripts only inline: plotly.js once in the head, then one small script per plot
    assert not re.search(r"<script[^>]*\bsrc=", text)
    plots = re.findall(r'<div class="plot" id="plot-([^"]+)">', text)
    assert plots == ["trace_sine", "trace_linear"]
    assert text.count("<script>") == 1 + len(plots)
    head = text[: text.index("</head>")]
    assert head.count("<script>") == 1 and "plotly.js" in head.lower()
    # the CSS loads nothing from outside (plotly.js itself mentions url( in strings)
    css = text[text.index("<style>") : text.index("</style>")]
    assert "url(" not in css
    sources = re.findall(r'<img[^>]* src="([^"]*)"', text)
    assert len(sources) == len(figures)
    for src, fig_path in zip(sources, figures.values(), strict=True):
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1]) == fig_path.read_bytes()
    # atomic write: no temporary sibling left behind
    assert not list(path.parent.glob(".report.html.*"))


def test_report_tables_hold_every_run(rep, report):
    tables = _tables(report[1])
    assert len(tables["sine-table"]) == 24
    assert len(tables["linear-table"]) == 3
    assert all(len(r) == 6 for r in tables["sine-table"])
    controllers = [r[0] for r in tables["linear-table"]]
    assert controllers == list(Controller)
    # the table shows the study's numbers (4 significant digits)
    first = rep.sine_rows()[0]
    assert float(tables["sine-table"][0][3]) == pytest.approx(first["nrmse_percent"], rel=1e-3)


def test_report_comparison_table_shows_the_computed_verdicts(rep, report):
    rows = comparison_rows(rep)
    table = _tables(report[1])["comparison-table"]
    assert len(table) == len(PAPER_RESULTS) == len(rows)
    for cells, row in zip(table, rows, strict=True):
        assert cells[0] == row["description"]
        assert cells[3] == row["ours_text"]
        assert cells[4] == row["verdict"]


def test_report_header_describes_stage_controller_and_observer(rep, report):
    text = report[1]
    assert f"nanostage {nanostage.__version__}" in text
    # no clock time in the page: two identical runs write the same report (run.json has it)
    # (outside plotly.js, whose source holds date constants)
    prose = re.sub(r"<script>.*?</script>", "", text, flags=re.S)
    assert not re.search(r"\d{4}-\d\d-\d\d \d\d:\d\d", prose)
    assert "10 kg" in text and "10 N/A" in text and "GMS" in text
    assert "coulomb_force = 0.2" in text
    assert "noise 0.3 nm RMS" in text
    assert f"{rep.pid.kp:.4g} A/m" in text
    assert f"{rep.bandwidth_hz:g} Hz" in text
    s = rep.stage
    bw = rep.config.build(s.mass, s.force_constant, s.control_period).bandwidth_hz()
    assert f"{bw:.4g} Hz" in text
    assert "velocity-scaled" in text


def test_report_escapes_text_and_keeps_extra_html(report):
    text = report[1]
    assert "&lt;script&gt;alert(1)&lt;/script&gt; &amp; friends" in text
    assert "Constant R &lt;at speed&gt;" in text
    assert '<p id="extra-body">extra &amp; raw</p>' in text


def test_report_refuses_an_image_it_cannot_embed(rep, tmp_path):
    bad = tmp_path / "figure.bmp"
    bad.write_bytes(b"BM")
    with pytest.raises(ValueError, match=r"cannot embed figure\.bmp"):
        write_page(tmp_path / "r.html", "t", [paper_section(rep, {"x": bad})])
    assert not (tmp_path / "r.html").exists()


# -- comparison rows on the study ----------------------------------------------------------
def test_comparison_rows_have_the_documented_keys(rep):
    rows = comparison_rows(rep)
    assert [r["key"] for r in rows] == [r.key for r in PAPER_RESULTS]
    for row in rows:
        assert tuple(row) == ROW_KEYS
        assert row["verdict"] in VERDICTS - {NOT_EVALUATED}
        assert row["rule"]
    json.dumps(rows, allow_nan=False)  # summary.json stays valid JSON


def test_comparison_rows_follow_the_rules_on_the_study(rep):
    rows = {r["key"]: r for r in comparison_rows(rep)}
    pid = rep.nrmse("sine", "pid", 0.5, 2e-6)
    kf = rep.nrmse("sine", "pid+kf", 0.5, 2e-6)
    assert rows["sine_pid"]["ours"] == pid
    assert rows["sine_pid"]["verdict"] == value_verdict(pid, 8.42)
    assert rows["sine_kf"]["verdict"] == value_verdict(kf, 0.56)
    assert rows["sine_ratio"]["ours"] == pytest.approx(pid / kf, rel=1e-12)
    assert rows["sine_ratio"]["verdict"] == value_verdict(pid / kf, 15.0)
    lin = {r["controller"]: r["nrmse_percent"] for r in rep.linear_rows()}
    ratio = lin["pid"] / lin["pid+kf-adaptive"]
    assert rows["linear_ratio_adaptive"]["ours"] == pytest.approx(ratio, rel=1e-12)
    assert rows["linear_ratio_adaptive"]["verdict"] == value_verdict(ratio, 20.0)
    # trends recomputed directly from the sine rows
    sine = rep.sine_rows()
    grid = {
        (r["frequency_hz"], r["amplitude_nm"]): r["nrmse_percent"]
        for r in sine
        if r["controller"] == "pid"
    }
    amps = sorted({a for _, a in grid})
    falls = [
        all(grid[(f, a1)] > grid[(f, a2)] for a1, a2 in itertools.pairwise(amps))
        for f in paper.SINE_FREQUENCIES_HZ
    ]
    assert rows["trend_pid_amplitude"]["verdict"] == share_verdict(sum(falls), len(falls))
    spread = [
        max(grid[(f, a)] for f in paper.SINE_FREQUENCIES_HZ)
        / min(grid[(f, a)] for f in paper.SINE_FREQUENCIES_HZ)
        for a in amps
    ]
    flat = sum(s < comparison.FLAT_RATIO for s in spread)
    assert rows["trend_pid_frequency"]["verdict"] == share_verdict(flat, len(spread))
    assert rows["trend_pid_frequency"]["ours"] == pytest.approx(max(spread), rel=1e-12)


# -- the rules on synthetic inputs ---------------------------------------------------------
@pytest.mark.parametrize(
    ("ours", "paper_value", "expected"),
    [
        (15.0, 15.0, REPRODUCED),
        (22.4, 15.0, REPRODUCED),  # 1.49x
        (10.1, 15.0, REPRODUCED),  # 1.485x below
        (22.6, 15.0, PARTLY),  # 1.51x
        (5.0, 15.0, PARTLY),  # exactly 3x below: the boundary belongs to "partly"
        (45.0, 15.0, PARTLY),
        (45.5, 15.0, NOT_REPRODUCED),
        (0.59, 8.42, NOT_REPRODUCED),
        (math.nan, 8.42, NOT_REPRODUCED),
        (math.inf, 8.42, NOT_REPRODUCED),
        (0.0, 8.42, NOT_REPRODUCED),
        (None, 8.42, NOT_EVALUATED),
    ],
)
def test_value_verdict(ours, paper_value, expected):
    assert value_verdict(ours, paper_value) == expected


@pytest.mark.parametrize(
    ("holding", "cases", "expected"),
    [
        (3, 3, REPRODUCED),
        (2, 3, PARTLY),
        (2, 4, PARTLY),
        (1, 3, NOT_REPRODUCED),
        (0, 0, NOT_EVALUATED),
    ],
)
def test_share_verdict(holding, cases, expected):
    assert share_verdict(holding, cases) == expected


AMPLITUDES_NM = tuple(a * 1e9 for a in paper.SINE_AMPLITUDES_M)
FREQUENCIES = paper.SINE_FREQUENCIES_HZ


class FakeRep:
    """The two accessors comparison_rows reads, from plain functions of (f, a)."""

    def __init__(self, pid=None, kf=None, peak_ratio=None, linear=None, grid=True, to_edge=0.3):
        pid = pid or (lambda f, a: 8.42 * (2000.0 / a) ** 0.5)
        kf = kf or (lambda f, a: 0.56 * (2000.0 / a) ** 0.5 * (1 + 0.2 * (f - 0.5)))
        peak_ratio = peak_ratio or (lambda f, a: 10.0)
        self._sine = []
        for f in FREQUENCIES if grid else ():
            for a in AMPLITUDES_NM:
                kf_peak = 3.0 * kf(f, a) * a / 100
                for c, n, pk in (
                    ("pid", pid(f, a), peak_ratio(f, a) * kf_peak),
                    ("pid+kf", kf(f, a), kf_peak),
                ):
                    self._sine.append(
                        {
                            "frequency_hz": f,
                            "amplitude_nm": a,
                            "controller": c,
                            "nrmse_percent": n,
                            "rms_error_nm": n * a / 100 / math.sqrt(2),
                            "peak_error_nm": pk,
                        }
                    )
        linear = linear or {
            "pid": (2e-4, 2000.0),
            "pid+kf": (1e-5, 6000.0),
            "pid+kf-adaptive": (1e-5, 300.0),
        }
        self._linear = [
            {
                "controller": c,
                "nrmse_percent": n,
                "rms_error_nm": pk / 3,
                "peak_error_nm": pk,
                "peak_to_reversal_s": to_edge,
                "stable": True,
            }
            for c, (n, pk) in linear.items()
        ]

    def sine_rows(self):
        return list(self._sine)

    def linear_rows(self):
        return list(self._linear)


def _verdicts(fake) -> dict[str, str]:
    return {r["key"]: r["verdict"] for r in comparison_rows(fake)}


def test_a_study_like_the_paper_is_reproduced_everywhere():
    # 8.42 % and 0.56 % at 0.5 Hz / 2000 nm, PID independent of f, observer rising 1.2x,
    # peak-error ratio 10x, linear ratio 20x, PID linear peak 2000 nm 0.3 s from a stop,
    # constant-R peak 6000 nm cured 20-fold, observer NRMSE falling with the amplitude
    rows = comparison_rows(FakeRep())
    assert {r["key"]: r["verdict"] for r in rows} == {r.key: REPRODUCED for r in PAPER_RESULTS}
    by_key = {r["key"]: r for r in rows}
    assert by_key["sine_pid"]["ours"] == pytest.approx(8.42)
    assert by_key["trend_pid_frequency"]["ours_text"].startswith("yes")


def test_numbers_far_from_the_paper_are_not_reproduced():
    fake = FakeRep(
        pid=lambda f, a: 0.6 * (2000.0 / a) ** 0.5,  # 14x below the paper
        kf=lambda f, a: 0.2 * (2000.0 / a) ** 0.5,  # ratio 3x
        peak_ratio=lambda f, a: 3.0,
        linear={"pid": (6e-5, 30.0), "pid+kf": (1e-5, 7.0), "pid+kf-adaptive": (1.3e-5, 8.0)},
    )
    v = _verdicts(fake)
    assert v["sine_pid"] == NOT_REPRODUCED
    assert v["sine_kf"] == PARTLY  # 0.2 vs 0.56: 2.8x
    assert v["sine_ratio"] == NOT_REPRODUCED  # 3x vs 15x
    assert v["sine_error_amplitude_ratio"] == NOT_REPRODUCED  # 3x everywhere vs 10x
    assert v["linear_ratio_adaptive"] == NOT_REPRODUCED  # 4.6x vs 20x
    assert v["linear_pid_peak"] == PARTLY  # 30 nm vs 2000 nm, but at a stop
    assert v["constant_r_oscillation"] == NOT_REPRODUCED  # 7 nm, adaptive no better


def test_error_amplitude_ratio_is_judged_at_the_headline_sine_only():
    # Figs. 4-5 show 0.5 Hz / 2000 nm only: the other grid points do not count
    head = lambda f, a: 10.0 if (f == 0.5 and a == 2000.0) else 2.0  # noqa: E731
    row = {r["key"]: r for r in comparison_rows(FakeRep(peak_ratio=head))}
    assert row["sine_error_amplitude_ratio"]["verdict"] == REPRODUCED
    assert row["sine_error_amplitude_ratio"]["ours"] == pytest.approx(10.0)
    assert "over the grid 2-10x" in row["sine_error_amplitude_ratio"]["ours_text"]
    off = lambda f, a: 4.0 if (f == 0.5 and a == 2000.0) else 10.0  # noqa: E731
    assert _verdicts(FakeRep(peak_ratio=off))["sine_error_amplitude_ratio"] == PARTLY  # 2.5x


def test_linear_pid_peak_verdicts():
    # Fig. 8: almost 2000 nm at the motion reversals (rule: 1.5x, within 0.5 s of a stop)
    far = {"pid": (2e-4, 2500.0), "pid+kf": (1e-5, 6000.0), "pid+kf-adaptive": (1e-5, 300.0)}
    assert _verdicts(FakeRep(linear=far, to_edge=2.0))["linear_pid_peak"] == PARTLY
    small = {"pid": (2e-4, 300.0), "pid+kf": (1e-5, 6000.0), "pid+kf-adaptive": (1e-5, 300.0)}
    assert _verdicts(FakeRep(linear=small, to_edge=2.0))["linear_pid_peak"] == NOT_REPRODUCED
    assert _verdicts(FakeRep(to_edge=math.inf))["linear_pid_peak"] == PARTLY


def test_observer_amplitude_trend_verdicts():
    # Fig. 7: with the observer NRMSE falls with the amplitude at every frequency
    bump = lambda f, a: 0.56 * (2000.0 / a) ** 0.5 * (3.0 if (f == 1.5 and a == 5000) else 1.0)  # noqa: E731
    assert _verdicts(FakeRep(kf=bump))["trend_kf_amplitude"] == PARTLY  # 2 of 3 fall
    flat = lambda f, a: 0.56  # noqa: E731
    assert _verdicts(FakeRep(kf=flat))["trend_kf_amplitude"] == NOT_REPRODUCED


def test_pid_amplitude_trend_verdicts():
    bump = lambda f, a: 8.42 * (2000.0 / a) ** 0.5 * (3.0 if (f == 1.5 and a == 5000) else 1.0)  # noqa: E731
    assert _verdicts(FakeRep(pid=bump))["trend_pid_amplitude"] == PARTLY  # 2 of 3 fall
    rising = lambda f, a: 8.42 * (a / 2000.0) ** 0.5  # noqa: E731
    row = {r["key"]: r for r in comparison_rows(FakeRep(pid=rising))}["trend_pid_amplitude"]
    assert row["verdict"] == NOT_REPRODUCED
    assert row["ours_text"].startswith("no")


def test_pid_frequency_trend_verdicts():
    mild = lambda f, a: 8.42 * (2000.0 / a) ** 0.5 * (1 + 0.2 * (f - 0.5))  # noqa: E731
    assert _verdicts(FakeRep(pid=mild))["trend_pid_frequency"] == REPRODUCED  # 1.2x < 1.3
    # 1.5x at the two small amplitudes, flat at the two large ones
    half = lambda f, a: 8.42 * (2000.0 / a) ** 0.5 * (1 + 0.5 * (f - 0.5) * (a < 3000))  # noqa: E731
    assert _verdicts(FakeRep(pid=half))["trend_pid_frequency"] == PARTLY
    prop = lambda f, a: 8.42 * (2000.0 / a) ** 0.5 * f / 0.5  # noqa: E731
    row = {r["key"]: r for r in comparison_rows(FakeRep(pid=prop))}["trend_pid_frequency"]
    assert row["verdict"] == NOT_REPRODUCED
    assert row["ours_text"] == "no, grows 3-fold over the frequencies"
    assert row["ours"] == pytest.approx(3.0)


def test_observer_frequency_trend_verdicts():
    def kf(scale):
        return lambda f, a: 0.56 * (2000.0 / a) ** 0.5 * scale(f, a)

    assert _verdicts(FakeRep(kf=kf(lambda f, a: 1 + 0.9 * (f - 0.5))))["trend_kf_frequency"] == (
        REPRODUCED  # 1.9x from 0.5 to 1.5 Hz
    )
    steep = {r["key"]: r for r in comparison_rows(FakeRep(kf=kf(lambda f, a: f / 0.5 * 2)))}
    assert steep["trend_kf_frequency"]["verdict"] == PARTLY  # rises 3x: not slight
    assert "more than slight" in steep["trend_kf_frequency"]["ours_text"]
    falling = kf(lambda f, a: 1.0 / f)
    assert _verdicts(FakeRep(kf=falling))["trend_kf_frequency"] == NOT_REPRODUCED
    one = kf(lambda f, a: (1 + (f - 0.5)) if a == 1000 else 1.0 / f)  # rises at 1 of 4
    assert _verdicts(FakeRep(kf=one))["trend_kf_frequency"] == NOT_REPRODUCED


def test_constant_r_verdicts():
    partly = {"pid": (2e-4, 2e3), "pid+kf": (1e-5, 6000.0), "pid+kf-adaptive": (1e-5, 5000.0)}
    assert _verdicts(FakeRep(linear=partly))["constant_r_oscillation"] == PARTLY
    cured = {"pid": (2e-4, 2e3), "pid+kf": (1e-5, 60.0), "pid+kf-adaptive": (1e-5, 5.0)}
    assert _verdicts(FakeRep(linear=cured))["constant_r_oscillation"] == PARTLY


def test_missing_data_and_unknown_keys_are_not_evaluated():
    empty = FakeRep(grid=False, linear={"x": (1.0, 1.0)})
    rows = comparison_rows(empty)
    assert {r["verdict"] for r in rows} == {NOT_EVALUATED}
    extra = (*PAPER_RESULTS, PaperResult("new", "a later claim", 1.0, "x", "Fig. 99"))
    last = comparison_rows(FakeRep(), extra)[-1]
    assert last["key"] == "new" and last["verdict"] == NOT_EVALUATED


def test_an_unstable_headline_run_is_not_reproduced_and_stays_valid_json():
    nan_head = lambda f, a: math.nan if (f == 0.5 and a == 2000) else 8.42  # noqa: E731
    rows = {r["key"]: r for r in comparison_rows(FakeRep(pid=nan_head))}
    assert rows["sine_pid"]["verdict"] == NOT_REPRODUCED
    assert rows["sine_pid"]["ours"] is None
    assert rows["sine_ratio"]["verdict"] == NOT_REPRODUCED
    json.dumps(list(rows.values()), allow_nan=False)


# -- documentation -------------------------------------------------------------------------
@pytest.mark.parametrize(
    "name",
    [
        "nanostage.studies.paper.figures.save_paper_figures",
        "nanostage.studies.paper.figures.fig_trajectory",
        "nanostage.studies.paper.figures.fig_sine",
        "nanostage.studies.paper.figures.fig_nrmse",
        "nanostage.studies.paper.figures.fig_linear",
        "nanostage.studies.paper.figures.fig_friction_sine",
        "nanostage.studies.paper.figures.fig_friction_linear",
        "nanostage.studies.paper.section.paper_section",
        "nanostage.report.html.write_page",
        "nanostage.report.html.figure_html",
        "nanostage.report.plotting.new_figure",
        "nanostage.report.plotting.save_png",
        "nanostage.studies.paper.comparison.comparison_rows",
        "nanostage.studies.paper.comparison.value_verdict",
        "nanostage.studies.paper.comparison.share_verdict",
    ],
)
def test_public_functions_have_numpydoc_docstrings(name):
    required = {"GL08", "SS01", "PR01", "PR02", "RT01"}
    errors = [(c, m) for c, m in validate(name)["errors"] if c in required]
    assert not errors, errors


def test_error_axis_limits_cover_the_metric_windows(rep):
    # Figs. 4-5 share one limit: the larger of the two runs' peak errors in the window
    from nanostage.studies.paper.figures import _error_limit

    runs = [(rep.result("sine", c), 2.0) for c in ("pid", "pid+kf")]
    peaks = [rep._outcome("sine", c, 0.5, 2e-6).peak_error_nm for c in ("pid", "pid+kf")]
    assert _error_limit(runs) == pytest.approx(1.1 * max(peaks), rel=1e-12)
    assert np.isfinite(_error_limit(runs))


# -- presentation: counts, links, numbers -------------------------------------------------
def test_report_opens_with_the_verdict_counts_of_the_comparison(rep, report):
    from collections import Counter

    from nanostage.studies.paper.comparison import verdict_counts

    rows = comparison_rows(rep)
    counts = {k.replace("_", " "): n for k, n in verdict_counts(rows).items()}
    assert sum(counts.values()) == len(rows)
    assert {k: v for k, v in counts.items() if v} == dict(Counter(r["verdict"] for r in rows))
    text = report[1]
    lead = text[text.index('<p class="lead counts">') :]
    lead = lead[: lead.index("</p>")]
    assert f"Of the paper's {len(rows)} reported results" in lead
    for verdict, n in counts.items():
        if n:
            assert f"{n} {verdict}</span>" in lead
    # the lead comes before the contents and the contents before the first section
    assert text.index("lead counts") < text.index('<nav class="toc">') < text.index("<h2")


def test_every_internal_link_of_the_report_has_its_target(report):
    text = report[1]
    ids = set(re.findall(r'\bid="([^"]+)"', text))
    targets = set(re.findall(r'href="#([^"]+)"', text))
    assert targets and targets <= ids, targets - ids
    # each figure is linked from the contents; the constant-R row from its why entry
    for name in FIGURE_NAMES:
        assert f'href="#{name}"' in text
    assert 'id="why-constant_r_oscillation"' in text


def test_comparison_rows_link_the_figures_their_source_cites(rep, report):
    from nanostage.studies.paper.section import cited_figures

    table = report[1][report[1].index('id="comparison-table"') :]
    table = table[: table.index("</table>")]
    for row in comparison_rows(rep):
        for n in cited_figures(row["source"]):
            names = [f for f in FIGURE_NAMES if f.startswith(f"fig{n:02d}_")]
            for name in names:
                assert f'href="#{name}"' in table, (row["key"], name)


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        ("Fig. 4, Table", [4]),
        ("Figs. 4-5 (about 10x)", [4, 5]),
        ("Figs. 8-10 (about 20x)", [8, 9, 10]),
        ("8.42 / 0.56", []),
        ("Fig. 6; Fig. 7", [6, 7]),
    ],
)
def test_cited_figures(source, expected):
    from nanostage.studies.paper.section import cited_figures

    assert cited_figures(source) == expected


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (10000.0, "10000"),
        (1000.0, "1000"),
        (0.58661, "0.5866"),
        (1.3e-05, "1.3e-05"),
        (2.5e8, "2.5e+08"),
        (12, "12"),
        (True, "yes"),
        (False, "no"),
        ("pid", "pid"),
    ],
)
def test_number_formatting_is_plain_where_exact(value, text):
    from nanostage.report.html import number

    assert number(value) == text
    if isinstance(value, float):
        # what is printed reads back to the value within its 4 significant digits
        assert float(text) == pytest.approx(value, rel=5e-4)


@pytest.mark.parametrize("n", [10, 37_500, 360_119])
def test_envelope_keeps_every_extreme_and_thins_the_tail_too(n):
    # invariant of min/max thinning: the global and every run's extremes survive, in time
    # order, and the result is at most max_points (+2 for the shorter last run) long
    from nanostage.sim.plot import envelope

    rng = np.random.default_rng(1)
    t = np.arange(n) / 6250.0
    y = np.cumsum(rng.standard_normal(n))
    tt, yy = envelope(t, y, 6000)
    assert tt.size <= 6002 and np.all(np.diff(tt) > 0)
    assert yy.max() == y.max() and yy.min() == y.min()
    if n > 6000:
        runs = 3000
        size = n // runs
        body = y[: runs * size].reshape(runs, size)
        kept = set(yy.tolist())
        assert set(body.max(axis=1).tolist()) <= kept and set(body.min(axis=1).tolist()) <= kept
