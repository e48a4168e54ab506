"""Throughput of ``nanostage sweep`` on a Dask LocalCluster, against the bare loop.

All in one run, on one sweep: the 2 s headline sine (0.5 Hz, 2000 nm) with the Kalman
observer on plants whose mass is drawn uniformly in [9.5, 10.5] kg.

- headline: ``--runs`` runs (10,000) on 2 workers, wall time of :func:`run_sweep`
  (batches written to Parquet, not the figures), the cluster's start-up apart;
  target <= 60 s on this 2-core machine;
- ``--ratio-runs`` runs (2,000) three ways, in ``--rounds`` interleaved rounds (the best
  of each way is used: the load of a shared machine drifts): the bare loop (``simulate``
  and the metrics in a plain ``for`` loop in this process, nothing else), the sweep on 1
  worker and on 2 workers; targets: 2 workers >= 1.7x 1 worker, sweep on 1 worker
  <= 10 % over the loop;
- the sweep's own overhead, read inside it: wall time x workers over the time the runs
  took inside the workers (contention hits both alike; the bare loop in this process
  shares it with the cluster's scheduler and was measured 2x slower than a worker here);
- the scheduler's overhead per task (1000 empty tasks through the same executor), the
  first batch of each worker against the others (loading the compiled loop from numba's
  cache, ``compiled`` = specialisations compiled instead of loaded), and the load average
  (the machine is shared: ratios measured in one run are what to read).

Run: ``.venv/bin/python benchmarks/bench_sweep.py [--runs 10000 --ratio-runs 2000]``
"""

from __future__ import annotations

import argparse
import logging
import os
import statistics
import tempfile
import time
from pathlib import Path


def make_spec(runs: int):
    from nanostage.studies.sweep import from_dict

    return from_dict(
        {
            "runs": runs,
            "seed": 0,
            "compensators": ["kalman"],
            "worst_cases": 0,
            "trajectory": {
                "kind": "sine",
                "amplitude_nm": 2000,
                "frequency_hz": 0.5,
                "duration_s": 2,
            },
            "uncertain": {"mass": {"distribution": "uniform", "low": 9.5, "high": 10.5}},
        },
        source="bench",
    )


def bare_loop(spec) -> float:
    """The same runs with no sweep around them: simulate + metrics in a for loop."""
    from nanostage.sim import simulate
    from nanostage.studies.controllers import build_controller
    from nanostage.studies.sweep import noise_seed, plant_values

    pid, kf = build_controller(spec.controller("kalman"), spec.stage, spec.bandwidth_hz)
    ref, end, start = spec.trajectories[0].build(spec.stage.control_rate)
    t0 = time.perf_counter()
    for p in range(spec.plants):
        plant = spec.stage.replace(**plant_values(spec, p))
        r = simulate(
            plant, ref, pid, kf, seed=noise_seed(spec.seed, p), duration=end, metric_start=start
        )
        r.nrmse(start), r.rms_error(start), r.peak_error(start)
    return time.perf_counter() - t0


def cluster(n: int):
    import distributed

    t0 = time.perf_counter()
    lc = distributed.LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",
        silence_logs=logging.ERROR,
    )
    client = distributed.Client(lc)
    return lc, client, time.perf_counter() - t0


def swept(spec, client, folder: Path, name: str):
    from nanostage.studies.sweep import run_sweep

    t0 = time.perf_counter()
    res = run_sweep(spec, folder / name, executor=client.get_executor(), publish=False)
    return time.perf_counter() - t0, res


def first_batches(*results) -> str:
    stats = [s for res in results for s in res.batch_stats]
    per_run = [s.wall_s / max(len(s.timings), 1) for s in stats]
    first = [s.wall_s / max(len(s.timings), 1) for s in stats if s.first_in_process]
    rest = [s.wall_s / max(len(s.timings), 1) for s in stats if not s.first_in_process]
    compiled = sum(s.compiled for s in stats)
    med = statistics.median(rest or per_run)
    return (
        f"first batch of each worker {', '.join(f'{1e3 * f:.1f}' for f in first)} ms/run vs "
        f"median {1e3 * med:.1f} ms/run of the others; loop specialisations compiled on the "
        f"workers: {compiled}"
    )


def task_overhead(client, n: int = 1000) -> float:
    ex = client.get_executor()
    futures = [ex.submit(abs, -i) for i in range(10)]
    [f.result() for f in futures]
    t0 = time.perf_counter()
    futures = [ex.submit(abs, -i) for i in range(n)]
    [f.result() for f in futures]
    return (time.perf_counter() - t0) / n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10_000)
    parser.add_argument("--ratio-runs", type=int, default=2_000)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    load0 = os.getloadavg()
    from nanostage.studies.sweep import run_batch

    big, small = make_spec(args.runs), make_spec(args.ratio_runs)
    run_batch(small, 0)  # compile or load the loop here once (and fill numba's cache)
    times: dict[str, list[float]] = {"bare": [], "one": [], "two": []}
    inside: dict[str, list[float]] = {"one": [], "two": []}
    stats = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        lc1, c1, start1 = cluster(1)
        lc2, c2, start2 = cluster(2)
        per_task = task_overhead(c2)
        # the three ways interleaved, round after round: a shared machine's load drifts
        # over minutes, so each ratio is read from the best round of each way
        for r in range(args.rounds):
            times["bare"].append(bare_loop(small))
            t, res = swept(small, c1, folder, f"one{r}")
            times["one"].append(t)
            inside["one"].append(t / sum(sum(b.timings) for b in res.batch_stats) - 1.0)
            t, res = swept(small, c2, folder, f"two{r}")
            times["two"].append(t)
            inside["two"].append(2 * t / sum(sum(b.timings) for b in res.batch_stats) - 1.0)
            stats.append(res)
        head, res = swept(big, c2, folder, "big")
        stats.append(res)
        for c, lc in ((c1, lc1), (c2, lc2)):
            c.close()
            lc.close()
    load1 = os.getloadavg()
    n = args.ratio_runs
    bare, one, two = (min(times[k]) for k in ("bare", "one", "two"))
    print(
        f"load average at start {load0[0]:.1f}, at end {load1[0]:.1f} "
        "(2 cores: above 2 other processes compete for them)"
    )
    print(f"headline: {args.runs} runs of the 2 s sine with the Kalman observer on 2 workers")
    print(
        f"  {head:7.1f} s ({1e3 * head / args.runs:.2f} ms/run, {big.batches} batches of "
        f"{big.batch_size}); cluster start-up {start2:.1f} s apart; target <= 60 s: "
        f"{'met' if head <= 60 else 'NOT met'}"
    )
    own = 2 * head / sum(sum(b.timings) for b in res.batch_stats) - 1.0
    print(f"  the sweep's own overhead in it (see below): {100 * own:+.1f} %")
    print(f"  {first_batches(*stats)}")
    print(f"{n} runs, three ways, {args.rounds} interleaved rounds (best; every round):")
    for key, label in (
        ("bare", "bare loop, this process"),
        ("one", "sweep, 1 worker"),
        ("two", "sweep, 2 workers"),
    ):
        each = ", ".join(f"{t:.1f}" for t in times[key])
        best = min(times[key])
        print(f"  {label:<24} {best:7.1f} s ({1e3 * best / n:.2f} ms/run; rounds: {each} s)")
    print(f"  (cluster start-up apart: 1 worker {start1:.1f} s, 2 workers {start2:.1f} s)")
    speedup, overhead = one / two, one / bare - 1.0
    print(
        f"  2 workers vs 1: {speedup:.2f}x  "
        f"(target >= 1.7x: {'met' if speedup >= 1.7 else 'NOT met'}); per round: "
        + ", ".join(f"{a / b:.2f}x" for a, b in zip(times["one"], times["two"], strict=True))
    )
    print(
        f"  sweep overhead over the bare loop: {100 * overhead:+.1f} %  "
        f"(target <= 10 %: {'met' if overhead <= 0.10 else 'NOT met'}); per round: "
        + ", ".join(
            f"{100 * (a / b - 1):+.0f} %" for a, b in zip(times["one"], times["bare"], strict=True)
        )
    )
    print(
        "  the sweep's own overhead (wall x workers / the runs' time inside the workers - 1; "
        "same processes, same moment): 1 worker "
        + ", ".join(f"{100 * x:+.1f} %" for x in inside["one"])
        + "; 2 workers "
        + ", ".join(f"{100 * x:+.1f} %" for x in inside["two"])
    )
    print(f"scheduler overhead per task (1000 empty tasks, 2 workers): {1e3 * per_task:.2f} ms")


if __name__ == "__main__":
    main()
