"""Example 1: the friction models side by side.

Computes the steady-state curve of every model and its response on a slow reversal path
with an inner loop, prints the hysteresis figures and saves a plot.

Run: ``python examples/01_friction_tour.py [OUT.png]``
"""

from __future__ import annotations

import sys

import matplotlib

matplotlib.use("Agg")

from nanostage.studies.friction_tour import friction_tour


def main(out: str = "friction_tour.png") -> None:
    tour = friction_tour()
    print(f"{'model':<14} {'F at +1 mm/s (N)':>17} {'peak pre-sliding F (N)':>23}")
    for name in tour.steady:
        f_slide = tour.steady[name][tour.velocity.searchsorted(1e-3)]
        loop = tour.hysteresis.get(name)
        peak = "static model" if loop is None else f"{abs(loop).max():.4f}"
        print(f"{name:<14} {f_slide:17.4f} {peak:>23}")
    tour.plot().savefig(out, dpi=100)
    print(f"saved {out}")


if __name__ == "__main__":
    main(*sys.argv[1:2])
