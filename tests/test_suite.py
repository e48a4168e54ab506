"""``nanostage.reproduce``'s schedule: the studies that start their jobs on one shared pool
and draw their figures in forked workers write what the same studies write one after the
other in this process, byte for byte; a figure failing in a worker publishes nothing."""

from __future__ import annotations

import pytest

from nanostage.parallel import can_fork
from nanostage.studies import reproduce
from nanostage.studies.constant_r import ConstantRStudy
from nanostage.studies.loop_analysis import LoopAnalysisStudy

pytestmark = pytest.mark.skipif(not can_fork(), reason="the shared pool needs fork")

# the two cheaper studies: the constant-R runs (started on the pool) and the loop analysis
# (run here meanwhile); the paper study's pool path is test_reproduce's
STUDIES = (ConstantRStudy(), LoopAnalysisStudy())


def test_shared_pool_writes_what_the_serial_run_writes(tmp_path):
    serial = reproduce(studies=STUDIES, workers=1, out=tmp_path / "serial")
    pooled = reproduce(studies=STUDIES, workers=2, out=tmp_path / "pooled")
    names = sorted(p.name for p in (tmp_path / "serial").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "pooled").iterdir())
    assert {"analysis.json", "constant_r_study.png", "report.html"} <= set(names)
    for name in names:
        if name != "run.json":  # time of publishing and wall times
            a = (tmp_path / "serial" / name).read_bytes()
            assert a == (tmp_path / "pooled" / name).read_bytes(), name
    assert serial.summary == pooled.summary
    # and the figures drawn here, without a pool (each study's own save), are the same
    here = tmp_path / "here"
    here.mkdir()
    for result in serial.results.values():
        result.save(here)
    drawn = sorted(p.name for p in here.glob("*.png"))
    assert drawn and set(drawn) <= set(names)
    for name in drawn:
        assert (here / name).read_bytes() == (tmp_path / "pooled" / name).read_bytes(), name
    assert [s.title for s in serial.sections] == [s.title for s in pooled.sections]
    # the studies' wall times cover their own jobs, not the wait for the others
    assert 0 < pooled["constant_r"].wall_time_s and 0 < pooled["loop_analysis"].wall_time_s


def test_a_figure_failing_in_a_worker_publishes_nothing(tmp_path, monkeypatch):
    import nanostage.analysis.figures as figures

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    # patched before the figure pool forks: its workers inherit the failing writer
    monkeypatch.setattr(figures, "save_png", full)
    dest = tmp_path / "half"
    with pytest.raises(OSError, match="No space left"):
        reproduce(studies=(LoopAnalysisStudy(),), workers=2, out=dest)
    assert not dest.exists()
    assert not list(tmp_path.glob(".*"))
