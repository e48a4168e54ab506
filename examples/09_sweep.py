"""Example 9: a robustness sweep of examples/09_sweep.toml, on a local Dask cluster.

Loads the spec, keeps its spreads, compensators and trajectory but only the first
``RUNS`` plants and one worst case per compensator (the spec asks for 200 plants and 3:
``nanostage sweep examples/09_sweep.toml`` runs them all), runs the sweep on a
LocalCluster of 2 worker processes into a temporary folder, and prints the NRMSE
percentiles and unstable fraction per compensator with the parameter the NRMSE is most
sensitive to (Spearman's rank correlation).

Run: ``python examples/09_sweep.py``
"""

from __future__ import annotations

import dataclasses
import tempfile
from pathlib import Path

from nanostage.studies.sweep import load, run_sweep

RUNS = 8


def main() -> None:
    spec = load(Path(__file__).with_name("09_sweep.toml"))
    spec = dataclasses.replace(spec, runs=RUNS, batch_size=2, worst_cases=1)
    with tempfile.TemporaryDirectory() as tmp:
        result = run_sweep(spec, Path(tmp) / "sweep", workers=2)
        files = sorted(p.name for p in (Path(tmp) / "sweep").iterdir())
    s = result.summary
    print(f"{s['runs']} runs ({spec.plants} plants x {len(spec.compensators)} compensators)")
    print(
        f"{'compensator':<16} {'p50 %':>8} {'p95 %':>8} {'max %':>8} {'unstable':>9}  "
        "most sensitive to"
    )
    trajectory = spec.trajectories[0].name
    for name, c in s["compensators"].items():
        rho = {k: v for k, v in s["sensitivity"][trajectory][name].items() if v is not None}
        top = max(rho, key=lambda k: abs(rho[k])) if rho else "-"
        top_text = f"{top} (rho {rho[top]:+.2f})" if rho else "-"
        print(
            f"{name:<16} {c['p50_nrmse_percent']:8.4f} {c['p95_nrmse_percent']:8.4f} "
            f"{c['max_nrmse_percent']:8.4f} {100 * c['unstable_fraction']:8.1f}%  {top_text}"
        )
    print("wrote", ", ".join(files))


if __name__ == "__main__":
    main()
