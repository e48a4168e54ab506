"""nanostage.parallel: submit_map's pending results, the pool workers' one BLAS thread, and
the figures drawn in other processes (checked against concurrent.futures' own ordering
and threadpoolctl's report of the BLAS library)."""

from __future__ import annotations

import pickle
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from nanostage.parallel import can_fork, parallel_map, process_pool, submit_map

needs_fork = pytest.mark.skipif(not can_fork(), reason="no fork start method here")


def _square(x: float) -> float:
    return x * x


def _blas_threads(_: int) -> list[int]:
    # SciPy's OpenBLAS is NumPy's sibling, not the same library: inherited from the parent
    # or loaded here, it too runs one thread
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_info

    return [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]


def test_submit_map_returns_at_once_and_keeps_the_items_order():
    # concurrent.futures: submit returns a Future at once; results come in submission order
    # here whatever order the jobs end in (the sleeps end them in reverse)
    def late(x: float) -> float:
        time.sleep(0.02 * (3 - x))
        return x

    with ThreadPoolExecutor(3) as pool:
        t0 = time.perf_counter()
        pending = submit_map(late, [0, 1, 2], pool)
        handed_over = time.perf_counter() - t0
        seen = []
        assert pending.results(progress=seen.append) == [0, 1, 2]
        elapsed = time.perf_counter() - t0
    assert seen == [0, 1, 2]
    assert handed_over < 0.06  # the 0.06 s job had not ended when submit_map returned
    # the jobs' wall time lies between the longest job and the whole wait
    assert 0.06 <= pending.wall_time_s() <= elapsed


@needs_fork
def test_two_batches_share_one_pool_and_match_the_serial_map():
    items = [0.5, -2.0, 3.0, 7.0]
    with process_pool(2) as pool:
        a = submit_map(_square, items, pool)
        b = submit_map(abs, items, pool)
        assert b.results() == [abs(x) for x in items]
        assert a.results() == parallel_map(_square, items, workers=1)


@needs_fork
def test_pool_workers_use_one_blas_thread():
    # threadpoolctl reports the BLAS library's thread count as the worker sees it
    with process_pool(2) as pool:
        counts = submit_map(_blas_threads, [0, 1], pool).results()
    assert all(c and set(c) == {1} for c in counts), counts


def test_reproduce_runs_blas_on_one_thread_and_restores_it(monkeypatch):
    # threadpoolctl: the limit holds both OpenBLAS libraries while reproduce runs (the loop
    # analysis calls SciPy's), and the process's own setting comes back afterwards
    from threadpoolctl import threadpool_info

    import nanostage.studies.suite as suite

    before = [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]
    seen = []

    def record(studies, setup):
        seen.extend(lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas")
        return {}

    monkeypatch.setattr(suite, "_run", record)
    suite.reproduce(studies=(), workers=1)
    assert len(seen) >= 2 and set(seen) == {1}  # NumPy's and SciPy's
    after = [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]
    assert after[: len(before)] == before


def test_loop_curves_pickle_and_draw_the_same_figure(tmp_path):
    # the curves the report's workers get draw the PNG the analysed loop itself draws, byte
    # for byte (python-control's systems stay behind: they do not pickle)
    from nanostage import Stage
    from nanostage.analysis.figures import FIGURES, LoopCurves
    from nanostage.report.plotting import save_png
    from nanostage.studies.loop_analysis.study import run_loop_analysis

    loops = run_loop_analysis(Stage.default()).loops
    curves = pickle.loads(pickle.dumps(tuple(LoopCurves.of(loop) for loop in loops)))
    for stem, plot, _ in FIGURES:
        a = save_png(plot(loops), tmp_path / f"a_{stem}.png").read_bytes()
        b = save_png(plot(curves), tmp_path / f"b_{stem}.png").read_bytes()
        assert a == b, stem
