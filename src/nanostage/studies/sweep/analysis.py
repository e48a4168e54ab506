"""What a sweep's table says: NRMSE percentiles, unstable fractions, sensitivities.

Percentiles (p50, p95, p99) and the maximum are of the NRMSE of the STABLE runs (an
unstable run has no meaningful error); the unstable fraction beside them counts every
run whose ``stable`` is False (diverged, saturated, cycled without tracking, or failed
with a reason). Percentiles are ``numpy.percentile`` with linear interpolation. The
sensitivity of the NRMSE to a parameter is Spearman's rank correlation over the stable
runs of one compensator on one trajectory (``scipy.stats.spearmanr``): +1 when the NRMSE
rises monotonically with the parameter, whatever the shape of the dependence.

With ``margins``, the loop margins are summarised per compensator over the plants (one
row per plant: the first trajectory's): the fraction whose linear loop is unstable, the
minimum, 5th percentile and median of the disk margin (0 for an unstable loop), the
largest peak of ``|S|`` of the stable loops, and how often the linear verdict and the
simulated one (``stable``, every trajectory) agree.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .spec import SweepSpec

PERCENTILES = (50, 95, 99)


def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _stats(nrmse: np.ndarray, stable: np.ndarray, cycle: np.ndarray) -> dict[str, Any]:
    ok = nrmse[stable & np.isfinite(nrmse)]
    out: dict[str, Any] = {
        "runs": int(nrmse.size),
        "stable_runs": int(ok.size),
        "unstable_fraction": float(np.mean(~stable)) if nrmse.size else None,
        # stable (bounded) but oscillating: counted apart, their NRMSE is in the percentiles
        "limit_cycle_fraction": float(np.mean(cycle & stable)) if nrmse.size else None,
    }
    for q in PERCENTILES:
        out[f"p{q}_nrmse_percent"] = _num(float(np.percentile(ok, q))) if ok.size else None
    out["max_nrmse_percent"] = _num(float(ok.max())) if ok.size else None
    return out


def margin_stats(table, mask: np.ndarray, first: np.ndarray) -> dict[str, Any]:
    """The loop-margin summary of one compensator's rows ``mask`` (``first``: the rows of
    the first trajectory, one per plant)."""
    lin = np.asarray(table.column("linear_stable").to_pylist(), dtype=object)
    disk = np.asarray(table.column("disk_margin").to_numpy(zero_copy_only=False), dtype=float)
    peak = np.asarray(table.column("peak_sensitivity").to_numpy(zero_copy_only=False), dtype=float)
    stable = np.asarray(table.column("stable").to_numpy(zero_copy_only=False), dtype=bool)
    known = np.array([v is not None for v in lin], dtype=bool)
    lin_ok = np.array([bool(v) for v in lin], dtype=bool)
    plants = mask & first & known
    d = disk[plants & np.isfinite(disk)]
    pk = peak[plants & lin_ok & np.isfinite(peak)]
    both = mask & known
    return {
        "plants": int(plants.sum()),
        "linear_unstable_fraction": float(np.mean(~lin_ok[plants])) if plants.any() else None,
        "min_disk_margin": _num(float(d.min())) if d.size else None,
        "p5_disk_margin": _num(float(np.percentile(d, 5))) if d.size else None,
        "p50_disk_margin": _num(float(np.percentile(d, 50))) if d.size else None,
        "max_peak_sensitivity": _num(float(pk.max())) if pk.size else None,
        "agreement": float(np.mean(lin_ok[both] == stable[both])) if both.any() else None,
    }


def summarize(table, spec: SweepSpec) -> dict[str, Any]:
    """The ``summary.json`` of a sweep.

    Parameters
    ----------
    table : pyarrow.Table
        The runs (``runs.parquet``).
    spec : SweepSpec
        The sweep.

    Returns
    -------
    dict
        ``compensators`` (per compensator over every trajectory: runs, stable runs,
        unstable fraction, p50/p95/p99/max NRMSE), ``by_trajectory`` (the same per
        trajectory and compensator), ``sensitivity`` (Spearman's rho per trajectory,
        compensator and parameter), ``reasons`` (count of each reason a run is not
        stable), with ``margins`` the loop margins per compensator
        (:func:`margin_stats`), the sweep's size, seed and spec hash.
    """
    cols = {
        c: np.asarray(table.column(c).to_numpy(zero_copy_only=False))
        for c in ("nrmse_percent", "stable")
    }
    nrmse = cols["nrmse_percent"].astype(float)
    stable = cols["stable"].astype(bool)
    cycle = np.asarray(table.column("limit_cycle").to_numpy(zero_copy_only=False), dtype=bool)
    comp = np.asarray(table.column("compensator").to_pylist(), dtype=object)
    traj = np.asarray(table.column("trajectory").to_pylist(), dtype=object)
    reasons: dict[str, int] = {}
    for r, s in zip(table.column("reason").to_pylist(), stable, strict=True):
        if not s:
            key = r or "unstable"
            reasons[key] = reasons.get(key, 0) + 1
    summary: dict[str, Any] = {
        "runs": int(table.num_rows),
        "plants": spec.plants,
        "seed": spec.seed,
        "spec_hash": spec.digest(),
        "preset": spec.preset,
        "bandwidth_hz": spec.bandwidth_hz,
        "pid_options": dict(spec.pid_options),
        "parameters": {n: d.describe() for n, d in spec.uncertain},
        "compensators": {},
        "by_trajectory": {},
        "sensitivity": {},
        "reasons": dict(sorted(reasons.items(), key=lambda kv: -kv[1])),
    }
    for c in spec.compensators:
        mask = comp == c
        summary["compensators"][c] = _stats(nrmse[mask], stable[mask], cycle[mask])
    for t in spec.trajectories:
        summary["by_trajectory"][t.name] = {}
        summary["sensitivity"][t.name] = {}
        for c in spec.compensators:
            mask = (comp == c) & (traj == t.name)
            summary["by_trajectory"][t.name][c] = _stats(nrmse[mask], stable[mask], cycle[mask])
            summary["sensitivity"][t.name][c] = sensitivity(table, spec, mask)
    if spec.margins:
        first = traj == spec.trajectories[0].name
        summary["margins"] = {c: margin_stats(table, comp == c, first) for c in spec.compensators}
    return summary


def sensitivity(table, spec: SweepSpec, mask: np.ndarray) -> dict[str, float | None]:
    """Spearman's rank correlation of the NRMSE with each parameter over ``mask``'s stable
    runs.

    Parameters
    ----------
    table : pyarrow.Table
        The runs.
    spec : SweepSpec
        The sweep.
    mask : numpy.ndarray
        Rows to use (one compensator on one trajectory).

    Returns
    -------
    dict
        Parameter name to rho, None where it is undefined (fewer than 3 stable runs, or
        the parameter or the NRMSE constant over them).
    """
    from scipy.stats import spearmanr

    nrmse = np.asarray(table.column("nrmse_percent").to_numpy(zero_copy_only=False), dtype=float)
    stable = np.asarray(table.column("stable").to_numpy(zero_copy_only=False), dtype=bool)
    use = mask & stable & np.isfinite(nrmse)
    out: dict[str, float | None] = {}
    for name, _ in spec.uncertain:
        x = np.asarray(table.column(name).to_numpy(zero_copy_only=False), dtype=float)[use]
        y = nrmse[use]
        if x.size < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
            out[name] = None
            continue
        rho = float(spearmanr(x, y).statistic)
        out[name] = _num(rho)
    return out


def worst_runs(table, spec: SweepSpec, count: int) -> dict[str, list[int]]:
    """The ``count`` worst runs of each compensator: unstable ones first (by run index),
    then the highest NRMSE.

    Parameters
    ----------
    table : pyarrow.Table
        The runs.
    spec : SweepSpec
        The sweep.
    count : int
        Runs per compensator.

    Returns
    -------
    dict
        Compensator name to run indices, worst first.
    """
    nrmse = np.asarray(table.column("nrmse_percent").to_numpy(zero_copy_only=False), dtype=float)
    stable = np.asarray(table.column("stable").to_numpy(zero_copy_only=False), dtype=bool)
    runs = np.asarray(table.column("run").to_numpy(), dtype=np.int64)
    comp = np.asarray(table.column("compensator").to_pylist(), dtype=object)
    out: dict[str, list[int]] = {}
    for c in spec.compensators:
        idx = np.flatnonzero(comp == c)
        bad = idx[~stable[idx]]
        good = idx[stable[idx] & np.isfinite(nrmse[idx])]
        good = good[np.argsort(-nrmse[good], kind="stable")]
        out[c] = [int(runs[i]) for i in np.concatenate([bad, good])[:count]]
    return out
