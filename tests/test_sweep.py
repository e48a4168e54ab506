"""``nanostage sweep``: spec checks, parameter addressing, seeds, a real Dask cluster,
and a sweep killed with SIGKILL and resumed (docs/sweeps.md)."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from nanostage import Stage
from nanostage.friction import LuGre
from nanostage.studies import sweep
from nanostage.studies.sweep import distributions, parameters, sampling
from nanostage.studies.sweep.store import parquet_bytes

distributed = pytest.importorskip("distributed")
pq = pytest.importorskip("pyarrow.parquet")

#: the minimal spec of issue 12, exactly as written there
MINIMAL = """
runs = 200
seed = 1
compensators = ["pid", "kalman"]
[trajectory]
kind = "sine"
amplitude_nm = 2000
frequency_hz = 0.5
duration_s = 2
[uncertain.mass]
distribution = "uniform"
low = 8.0
high = 12.0
[uncertain.force_constant]
distribution = "normal"
mean = 10.0
std = 0.5
"""

#: a short sweep: 0.2 s sines, every kind of spread, two compensators
SMALL = """
runs = {runs}
seed = 7
compensators = ["pid", "kalman"]
batch_size = {batch}
worst_cases = 1
[trajectory]
kind = "sine"
amplitude_nm = 2000
frequency_hz = 5
duration_s = 0.2
[uncertain.mass]
distribution = "uniform"
low = 8.0
high = 12.0
[uncertain.force_constant]
distribution = "normal"
mean = 10.0
std = 0.5
low = 9.0
high = 11.0
[uncertain.friction.scale]
distribution = "lognormal"
median = 1.0
sigma = 0.3
[uncertain.measurement_delay]
distribution = "grid"
values = [0, 2]
"""


def _spec(tmp_path: Path, text: str, name: str = "spec.toml"):
    path = tmp_path / name
    path.write_text(text)
    return sweep.load(path)


@pytest.fixture(scope="module")
def cluster():
    """A real LocalCluster: 2 worker processes, one thread each (as the issue asks)."""
    import logging

    with (
        distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
            silence_logs=logging.ERROR,
        ) as lc,
        distributed.Client(lc) as client,
    ):
        yield client


# -- the spec --------------------------------------------------------------------------------
def test_minimal_spec_of_the_issue_parses(tmp_path):
    spec = _spec(tmp_path, MINIMAL)
    assert spec.plants == 200 and spec.total_runs == 400
    assert spec.compensators == ("pid", "kalman")
    assert [n for n, _ in spec.uncertain] == ["mass", "force_constant"]
    _, end, start = spec.trajectories[0].build(spec.stage.control_rate)
    # as `nanostage simulate`: 2 s of a 0.5 Hz sine is one period, evaluated from t = 0
    assert start == 0.0 and math.isclose(end, 2.0 - 1 / 6250)
    # every run is in exactly one batch
    plants = [p for b in range(spec.batches) for p in sweep.runner.batch_plants(spec, b)]
    assert plants == list(range(spec.plants))


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        ("colour = 1\n", "unknown key(s) colour"),
        ("[uncertain.mas]\ndistribution = 'uniform'\nlow = 1\nhigh = 2\n", "uncertain.mas"),
        (
            "[uncertain.friction.colomb_force]\ndistribution = 'uniform'\nlow = 1\nhigh = 2\n",
            "colomb_force",
        ),
        ("[uncertain.mass]\ndistribution = 'beta'\n", "uncertain.mass.distribution"),
        ("[uncertain.mass]\ndistribution = 'uniform'\nlow = 12\nhigh = 8\n", "uncertain.mass.high"),
        (
            "[uncertain.mass]\ndistribution = 'uniform'\nlow = -1\nhigh = 8\n",
            "uncertain.mass: bound -1",
        ),
        ("[uncertain.mass]\ndistribution = 'normal'\nmean = 10\nstd = 0\n", "uncertain.mass.std"),
        ("[uncertain.mass]\ndistribution = 'normal'\nmean = 10\nsd = 1\n", "unknown key(s) sd"),
        ("[uncertain.mass]\ndistribution = 'uniform'\nlow = '8'\nhigh = 9\n", "uncertain.mass.low"),
        ("[uncertain.measurement_delay]\ndistribution = 'normal'\nmean = 1\nstd = 1\n", "integer"),
        ("[uncertain.measurement_delay]\ndistribution = 'grid'\nvalues = [0, 1.5]\n", "values[1]"),
        ("plant = 3\n", "plant must be a stage TOML file name or a table"),
        ("[plant]\ncontrol_rate = 5000.0\n", "the controllers' clock"),
        ("[plant.mode]\nfrequency = -1.0\n", "plant: mode: frequency must be in"),
        (
            "[uncertain.mode.frequency]\ndistribution = 'uniform'\nlow = 100\nhigh = 200\n",
            "[plant.mode] table",
        ),
    ],
)
def test_bad_specs_name_the_key(tmp_path, extra, needle):
    base = 'runs = 2\ncompensators = ["pid"]\n'
    with pytest.raises(ValueError) as info:
        _spec(tmp_path, base + extra)
    assert needle in str(info.value)
    assert str(tmp_path / "spec.toml") in str(info.value)


def test_bad_compensator_and_cli_exit_2_nothing_written(tmp_path, capsys):
    from nanostage.cli import main

    path = tmp_path / "bad.toml"
    path.write_text('runs = 2\ncompensators = ["pid", "kalmann"]\n')
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "compensators[1]" in err[0] and "kalman-adaptive" in err[0]
    assert not out.exists() and not sweep.partial_dir(out).exists()


def test_every_registered_compensator_is_a_sweep_compensator(tmp_path):
    # issue 12: "uses issue 9's compensators when they exist": each kind of the registry
    # is designed, as in `nanostage compare`, on the nominal stage (never on a plant)
    from nanostage.compensators import DisturbanceObserver, ExtendedStateObserver
    from nanostage.studies.controllers import build_controller

    spec = _spec(tmp_path, 'runs = 1\ncompensators = ["pid", "dob", "eso", "feedforward"]\n')
    built = [build_controller(spec.controller(n), spec.stage) for n in spec.compensators]
    assert built[0][1] is None
    assert isinstance(built[1][1], DisturbanceObserver)
    assert isinstance(built[2][1], ExtendedStateObserver)
    assert built[3][1].kind == "feedforward"
    with pytest.raises(ValueError, match=r"compensators\[1\]: 'pid\+kf' repeats"):
        _spec(tmp_path, 'runs = 1\ncompensators = ["kalman", "pid+kf"]\n')


# -- parameters and draws ----------------------------------------------------------------
def test_parameter_paths_reach_nested_fields_and_refuse_unknown_ones():
    stage = Stage.default()
    plant = parameters.apply(
        stage, {"mass": 12.0, "friction.coulomb_force": 0.21, "measurement_delay": 3}
    )
    assert (plant.mass, plant.friction.coulomb_force, plant.measurement_delay) == (12.0, 0.21, 3)
    assert plant.friction.static_force == stage.friction.static_force
    assert "friction.coulomb_force" in parameters.addressable(stage)
    with pytest.raises(ValueError, match=r"has no field 'frequency'.*parameters of this stage"):
        parameters.apply(stage, {"friction.frequency": 1.0})
    # the owning class validates: Stage refuses a negative mass, naming the field
    with pytest.raises(ValueError, match="mass must be in"):
        parameters.apply(stage, {"mass": -1.0})


@pytest.mark.parametrize(
    "model",
    [
        Stage.default().friction,  # GMS
        LuGre(1e5, 300.0, 2.0, coulomb_force=0.2, static_force=0.3, stribeck_velocity=1e-3),
    ],
)
def test_friction_scale_scales_the_friction_force(model):
    """Every force-proportional field x k: the steady-state curve F(v) scales by k
    (GMS: F = sgn(v) s(v) + sigma2 v; LuGre: the same in steady sliding, Canudas de Wit
    et al. 1995 eq. 4), and the model's own validation still holds."""
    stage = Stage.default().replace(friction=model)
    scaled = parameters.apply(stage, {"friction.scale": 1.7}).friction
    v = np.array([-1e-2, -1e-4, 3e-5, 1e-3, 0.05])
    np.testing.assert_allclose(scaled.steady_state(v), 1.7 * model.steady_state(v), rtol=1e-12)
    assert type(scaled) is type(model)


def test_truncated_draws_match_scipy():
    """Inverse-CDF draws equal scipy.stats' truncnorm and lognorm quantiles, stay within
    their bounds, and integer uniforms are equally likely."""
    from scipy import stats

    u = np.linspace(0.0, 1.0, 101)[:-1] + 0.005
    d = distributions.parse(
        "x", {"distribution": "normal", "mean": 10, "std": 2, "low": 7, "high": 11}
    )
    ref = stats.truncnorm((7 - 10) / 2, (11 - 10) / 2, loc=10, scale=2).ppf(u)
    np.testing.assert_allclose(d.ppf(u), ref, rtol=1e-10)
    d = distributions.parse("x", {"distribution": "lognormal", "median": 0.2, "sigma": 0.3})
    np.testing.assert_allclose(d.ppf(u), stats.lognorm(s=0.3, scale=0.2).ppf(u), rtol=1e-10)
    d = distributions.parse("x", {"distribution": "uniform", "low": 0, "high": 3}, integer=True)
    draws = d.ppf(np.random.default_rng(0).random(40_000))
    counts = np.bincount(draws.astype(int), minlength=4)
    assert set(np.unique(draws)) == {0.0, 1.0, 2.0, 3.0}
    assert np.all(np.abs(counts / 40_000 - 0.25) < 0.01)  # 4.6 sigma of a binomial


def test_seeds_depend_on_the_plant_index_only(tmp_path):
    spec = _spec(tmp_path, SMALL.format(runs=3, batch=1))
    # the documented streams: numpy SeedSequence keyed like spawn()'s children
    ss = np.random.SeedSequence(7).spawn(5)[4]
    assert ss.spawn_key == (4,)
    expect = np.random.SeedSequence(7, spawn_key=(4, 1)).generate_state(1, dtype=np.uint32)[0]
    assert sampling.noise_seed(7, 4) == int(expect)
    forward = [sampling.plant_values(spec, p) for p in range(spec.plants)]
    backward = [sampling.plant_values(spec, p) for p in reversed(range(spec.plants))][::-1]
    assert forward == backward
    # the grid: plant p at grid point p // runs
    assert [v["measurement_delay"] for v in forward] == [0, 0, 0, 2, 2, 2]
    # adding a parameter leaves the other draws alone (streams keyed by name)
    more = _spec(
        tmp_path,
        SMALL.format(runs=3, batch=1) + "[uncertain.sensor_noise]\n"
        "distribution = 'uniform'\nlow = 0.1e-9\nhigh = 0.5e-9\n",
        "more.toml",
    )
    assert all(
        {k: v for k, v in sampling.plant_values(more, p).items() if k != "sensor_noise"}
        == forward[p]
        for p in range(spec.plants)
    )


def test_faults_are_rows_never_the_end_of_the_sweep(tmp_path):
    """A plant the stage refuses (a negative mass drawn from an unbounded normal) is a row
    with stable False and the stage's reason; a loop with 200x the design force constant
    oscillates instead of tracking (its linear loop is unstable: python-control's poles
    below) and is a row with stable False and that reason; the other runs of the batch
    are computed."""
    text = """
runs = 4
seed = 3
compensators = ["pid"]
batch_size = 8
[trajectory]
kind = "sine"
frequency_hz = 5
duration_s = 0.1
[uncertain.force_constant]
distribution = "grid"
values = [10.0, 2000.0]
[uncertain.mass]
distribution = "normal"
mean = 10.0
std = 12.0
"""
    spec = _spec(tmp_path, text)
    rows = sweep.run_batch(spec, 0).rows
    assert len(rows["run"]) == 8
    bad = [i for i, m in enumerate(rows["mass"]) if m <= 0]
    assert bad, "the seed draws at least one negative mass"
    for i in bad:
        assert not rows["stable"][i] and math.isnan(rows["nrmse_percent"][i])
        assert rows["reason"][i].startswith("invalid plant: mass must be in")
    ok = [i for i, m in enumerate(rows["mass"]) if m > 0]
    nominal_k = [i for i in ok if rows["force_constant"][i] == 10.0]
    high_k = [i for i in ok if rows["force_constant"][i] == 2000.0]
    assert nominal_k and high_k
    assert all(rows["stable"][i] and rows["tracking"][i] for i in nominal_k)
    assert all(rows["limit_cycle"][i] and rows["tracking"][i] is False for i in high_k)
    assert all(rows["nrmse_percent"][i] > 100 for i in high_k)
    assert all(not rows["stable"][i] for i in high_k)
    assert all(rows["reason"][i].startswith("limit cycle at") for i in high_k)


def test_a_plant_the_controllers_do_not_know(tmp_path):
    """``[plant.mode]`` gives every plant a structural mode the rigid nominal stage lacks;
    ``mode.frequency`` is then a parameter. The PID is the nominal stage's (80 Hz); the
    run on a 3 kHz mode is exactly ``simulate`` of that plant under it; at 150 Hz the
    linear loop is unstable (python-control: a closed-loop pole outside the unit circle,
    docs/analysis.md) and the sweep records a limit cycle near 146 Hz as the reason."""
    from nanostage import PID, FlexibleMode, simulate
    from nanostage.analysis.loop import _stability, loop_systems

    text = """
runs = 1
seed = 2
compensators = ["pid"]
batch_size = 2
[trajectory]
kind = "sine"
frequency_hz = 5
duration_s = 0.2
[plant.mode]
frequency = 1000.0
damping = 0.02
mass_ratio = 0.2
[uncertain.mode.frequency]
distribution = "grid"
values = [150.0, 3000.0]
"""
    spec = _spec(tmp_path, text)
    nominal = Stage.default()
    assert spec.stage == nominal and spec.plant.mode.frequency == 1000.0
    rows = sweep.run_batch(spec, 0).rows
    assert rows["mode.frequency"] == [150.0, 3000.0]
    pid = PID.for_stage(nominal, 80.0)
    ref, end, start = spec.trajectories[0].build(nominal.control_rate)
    plant = nominal.replace(mode=FlexibleMode(3000.0, 0.02, 0.2))
    direct = simulate(plant, ref, pid, None, seed=rows["noise_seed"][1], duration=end)
    assert rows["nrmse_percent"][1] == direct.nrmse(start) and rows["stable"][1]
    soft = nominal.replace(mode=FlexibleMode(150.0, 0.02, 0.2))
    assert not _stability(loop_systems(soft, pid).closed_loop)[0]
    assert not rows["stable"][0] and rows["reason"][0].startswith("limit cycle at")
    assert abs(float(rows["reason"][0].split()[3]) - 146.0) < 5.0


def test_margins_are_each_plants_linear_loop_under_the_nominal_design(tmp_path):
    """``margins = true``: per run, python-control's analysis of the PLANT's linear loop
    under the controllers designed on the nominal stage (nanostage.analysis.analyze_loop,
    checked against the simulated loop in tests/test_analysis.py). The nominal plant
    has the nominal loop's margins; 200x the force constant is a linearly unstable loop
    (disk margin 0), which the simulation finds too (agreement 1); the summary is the
    rows' statistics."""
    from nanostage import PID
    from nanostage.analysis import analyze_loop

    text = """
runs = 1
seed = 4
compensators = ["pid"]
margins = true
batch_size = 2
[trajectory]
kind = "sine"
frequency_hz = 5
duration_s = 0.1
[uncertain.force_constant]
distribution = "grid"
values = [10.0, 2000.0]
"""
    spec = _spec(tmp_path, text)
    rows = sweep.run_batch(spec, 0).rows
    nominal = analyze_loop(Stage.default(), PID.for_stage(Stage.default(), 80.0))
    assert rows["linear_stable"] == [True, False]
    assert rows["disk_margin"][0] == nominal.disk_margin
    assert rows["phase_margin_deg"][0] == nominal.phase_margin_deg
    assert rows["disk_margin"][1] == 0.0 and math.isnan(rows["peak_sensitivity"][1])
    assert rows["stable"] == [True, False]
    import pyarrow as pa

    from nanostage.studies.sweep.analysis import summarize

    table = pa.table({k: rows[k] for k in sweep.runner.columns(spec)})
    m = summarize(table, spec)["margins"]["pid"]
    assert m["plants"] == 2 and m["linear_unstable_fraction"] == 0.5
    assert m["min_disk_margin"] == 0.0 and m["agreement"] == 1.0
    assert m["max_peak_sensitivity"] == rows["peak_sensitivity"][0]
    with pytest.raises(ValueError, match="margins must be true or false, got 'yes'"):
        _spec(tmp_path, text.replace("margins = true", "margins = 'yes'"))


def test_interactive_plot_holds_every_stable_run_against_each_parameter(tmp_path):
    """Issue 15: zoom, pan and hover on the sweep's results: one panel per uncertain
    parameter, one trace per compensator, one point per stable run (its run index in the
    hover), the values those of runs.parquet."""
    import json

    import pyarrow as pa

    from nanostage.studies.sweep.interactive import runs_plot

    spec = _spec(tmp_path, MINIMAL.replace("runs = 200", "runs = 3"))
    rows = sweep.run_batch(spec, 0).rows
    table = pa.Table.from_pydict(rows)
    plot = runs_plot(spec, table)
    data = json.loads(plot.spec)["data"]
    assert len(data) == len(spec.uncertain) * len(spec.compensators)
    assert all(trace["x"] for trace in data)  # every plant of this spread is stable
    for trace in data:
        mine = [i for i, c in enumerate(rows["compensator"]) if c == trace["name"]]
        param = spec.uncertain[int(trace["xaxis"][1:] or 1) - 1][0]
        assert trace["customdata"] == [rows["run"][i] for i in mine if rows["stable"][i]]
        assert trace["x"] == [rows[param][i] for i in mine if rows["stable"][i]]
        assert trace["y"] == [rows["nrmse_percent"][i] for i in mine if rows["stable"][i]]
        assert param in trace["hovertemplate"]


# -- on a real cluster ---------------------------------------------------------------------
def test_results_do_not_depend_on_workers_order_or_batching(tmp_path, cluster):
    """Batches of 1 plant on 2 Dask workers (in completion order) == batches of 4 plants
    in this process, in reverse order; and the workers loaded the compiled loop from
    numba's cache instead of compiling it (cache=True)."""
    one = _spec(tmp_path, SMALL.format(runs=3, batch=1), "one.toml")
    four = _spec(tmp_path, SMALL.format(runs=3, batch=4), "four.toml")
    local = [sweep.run_batch(four, b) for b in reversed(range(four.batches))]
    res = sweep.run_sweep(one, tmp_path / "dask", executor=cluster.get_executor())
    assert res.batches_run == one.batches == 6
    assert len({s.worker for s in res.batch_stats}) == 2  # both workers took part
    assert all(s.compiled == 0 for s in res.batch_stats)
    table = res.table.to_pylist()
    rows = sorted(
        (
            dict(zip(b.rows, vals, strict=True))
            for b in local
            for vals in zip(*b.rows.values(), strict=True)
        ),
        key=lambda r: r["run"],
    )
    assert len(table) == len(rows) == 12
    for a, b in zip(table, rows, strict=True):
        assert a.keys() == b.keys()
        for key in a:
            same = a[key] == b[key] or (
                isinstance(a[key], float) and math.isnan(a[key]) and math.isnan(b[key])
            )
            assert same, (key, a[key], b[key])
    # the summary's percentiles are numpy's over the stable runs
    kf = [r["nrmse_percent"] for r in table if r["compensator"] == "kalman" and r["stable"]]
    assert math.isclose(
        res.summary["compensators"]["kalman"]["p95_nrmse_percent"], float(np.percentile(kf, 95))
    )
    out = tmp_path / "dask"
    for name in (
        "runs.parquet",
        "summary.json",
        "report.html",
        "nrmse_distribution.png",
        "worst_cases.png",
        "sensitivity.png",
        "run.json",
        "sweep.json",
    ):
        assert (out / name).is_file(), name
    assert "Robustness sweep" in (out / "report.html").read_text()
    assert not sweep.partial_dir(out).exists()
    # the same spec into the published folder: every batch is found, nothing runs
    again = sweep.run_sweep(one, out, executor=ThreadPoolExecutor(1))
    assert again.batches_run == 0 and again.table.equals(res.table)


def test_a_worker_killed_mid_sweep_is_retried_by_dask(tmp_path, cluster):
    """Issue 12: "a worker lost mid-sweep is retried by Dask". After the first batch is
    in, one worker process that holds tasks (``Client.processing()``) is SIGKILLed; its
    nanny starts a new one, the scheduler runs the lost tasks again (Dask's
    ``allowed-failures``), and the sweep ends with every batch and the rows of the same
    batches run in this process."""
    spec = _spec(tmp_path, SMALL.format(runs=5, batch=1).replace("0.2", "0.6"), "kill.toml")
    killed: list[int] = []

    def kill_a_busy_worker(done: int, total: int) -> None:
        if killed or done == 0:
            return
        busy = [w for w, tasks in cluster.processing().items() if tasks]
        if busy:
            pid = cluster.run(os.getpid, workers=busy[:1])[busy[0]]
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    res = sweep.run_sweep(
        spec, tmp_path / "out", executor=cluster.get_executor(), progress=kill_a_busy_worker
    )
    assert killed, "a worker held tasks when the first batch came back"
    assert res.batches_run == spec.batches == 10
    local = [sweep.run_batch(spec, b) for b in range(spec.batches)]
    expected = [v for b in local for v in b.rows["nrmse_percent"]]
    got = res.table.column("nrmse_percent").to_pylist()
    assert len(got) == len(expected) and all(
        a == b or (math.isnan(a) and math.isnan(b)) for a, b in zip(got, expected, strict=True)
    )
    cluster.wait_for_workers(2, timeout=60)


def test_sigkill_and_resume_gives_the_same_runs_parquet(tmp_path, cluster):
    """The CLI (on the cluster's scheduler, --scheduler) is SIGKILLed after some batches
    landed; the same command finishes the rest; runs.parquet is byte for byte the one of
    a sweep left alone. A partial folder of another spec is refused."""
    # 20 batches of one plant: on an idle machine they land a few ms apart, so the poll
    # below (every 10 ms) meets the sweep half-way
    text = SMALL.format(runs=10, batch=1).replace("worst_cases = 1", "worst_cases = 0")
    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(text)
    address = cluster.scheduler.address
    out = tmp_path / "killed"
    cmd = [
        sys.executable,
        "-m",
        "nanostage.cli",
        "sweep",
        str(spec_path),
        "--out",
        str(out),
        "--scheduler",
        address,
    ]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True
    )
    batches = sweep.partial_dir(out) / "batches"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if batches.is_dir() and len(list(batches.glob("batch-*.parquet"))) >= 2:
            break
        time.sleep(0.01)
    assert proc.poll() is None, proc.communicate()
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    landed = len(list(batches.glob("batch-*.parquet")))
    assert 2 <= landed < 20 and not out.exists()
    # another spec may not resume into this partial folder
    other = tmp_path / "other.toml"
    other.write_text(text.replace("seed = 7", "seed = 8"))
    from nanostage.cli import main

    assert main(["sweep", str(other), "--out", str(out), "--scheduler", address]) == 2
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr
    assert f"{landed} found on disk" in done.stdout
    alone = sweep.run_sweep(
        sweep.load(spec_path), tmp_path / "alone", executor=cluster.get_executor(), publish=False
    )
    assert alone.batches_run == 20
    # published runs.parquet is parquet_bytes(table): the sweep left alone writes these bytes
    assert (out / "runs.parquet").read_bytes() == parquet_bytes(alone.table)
    assert pq.read_table(out / "runs.parquet").equals(alone.table)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"] == 40 and set(summary["compensators"]) == {"pid", "kalman"}


def test_a_torn_batch_file_is_dropped_and_runs_again(tmp_path):
    """A batch file cut short (a power loss after the rename; a killed process cannot
    leave one) is not a Parquet file (no footer, Apache Parquet format spec): reopening
    the partial folder removes it, so the batch counts as not done."""
    spec = _spec(tmp_path, SMALL.format(runs=1, batch=1))
    store = sweep.BatchStore(tmp_path / "out", spec)
    store.open()
    store.write(sweep.run_batch(spec, 0))
    whole = store.root / "batches" / "batch-000000.parquet"
    data = whole.read_bytes()
    (store.root / "batches" / "batch-000001.parquet").write_bytes(data[: len(data) // 2])
    assert store.finished() == {0, 1}
    store.close()
    again = sweep.BatchStore(tmp_path / "out", spec)
    assert again.open() == 1 and again.finished() == {0}
    again.close()
