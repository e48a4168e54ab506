"""Example 13: a structural mode the controllers do not know, swept and analysed.

Runs the first ``RUNS`` plants of ``examples/13_unmodelled_mode.toml`` (the rigid
default stage as the nominal: the 80 Hz PID and the paper's observer; every plant with a
20 % / 2 % mode whose frequency is log-normal around 400 Hz; ``nanostage sweep`` runs
all 50) on a LocalCluster of 2 workers, and prints, per compensator, the highest mode
frequency whose run the sweep found unstable and the lowest it found stable. Beside
them, python-control's answer for the same loops: the mode frequency below which the
linear closed loop has a pole outside the unit circle (bisection on
``nanostage.analysis.loop_systems``, docs/analysis.md).

Run: ``python examples/13_unmodelled_mode.py``
"""

from __future__ import annotations

import dataclasses
import tempfile
from pathlib import Path

import numpy as np

from nanostage import FlexibleMode
from nanostage.analysis import loop_systems
from nanostage.analysis.loop import _stability
from nanostage.studies.controllers import build_controller
from nanostage.studies.sweep import load, run_sweep

RUNS = 24


def stability_boundary(spec, name: str, lo: float = 100.0, hi: float = 2000.0) -> float:
    """Mode frequency (Hz) below which the linear loop of ``name`` is unstable."""
    pid, comp = build_controller(spec.controller(name), spec.stage, spec.bandwidth_hz)
    mode = spec.plant.mode
    for _ in range(10):
        mid = np.sqrt(lo * hi)
        plant = spec.stage.replace(mode=FlexibleMode(mid, mode.damping, mode.mass_ratio))
        stable, _ = _stability(loop_systems(plant, pid, comp).closed_loop)
        lo, hi = (lo, mid) if stable else (mid, hi)
    return float(np.sqrt(lo * hi))


def main() -> None:
    spec = load(Path(__file__).with_name("13_unmodelled_mode.toml"))
    spec = dataclasses.replace(spec, runs=RUNS, batch_size=4, worst_cases=1)
    with tempfile.TemporaryDirectory() as tmp:
        table = run_sweep(spec, Path(tmp) / "sweep", workers=2).table.to_pandas()
    print(
        f"{len(table)} runs; mode frequency from {table['mode.frequency'].min():.0f} "
        f"to {table['mode.frequency'].max():.0f} Hz"
    )
    print(
        f"{'compensator':<12} {'unstable':>9} {'highest unstable':>17} {'lowest stable':>14}"
        f" {'python-control':>15}"
    )
    for name in spec.compensators:
        g = table[table.compensator == name]
        bad, good = g[~g.stable]["mode.frequency"], g[g.stable]["mode.frequency"]
        print(
            f"{name:<12} {100 * (~g.stable).mean():8.0f}% {bad.max():14.1f} Hz "
            f"{good.min():11.1f} Hz {stability_boundary(spec, name):12.1f} Hz"
        )
    unstable = table[~table.stable]
    cycles = unstable.reason.str.startswith("limit cycle at").mean()
    print(f"unstable runs that cycle without tracking: {100 * cycles:.0f} %")


if __name__ == "__main__":
    main()
