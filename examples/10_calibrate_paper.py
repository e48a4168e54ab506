"""Calibrate the stage and PID on the founding paper's PID-only facts (issue 14).

Fits the PID bandwidth (as a fraction of the highest crossover the mode's
gain-stabilisation rule of PID.for_stage allows on the candidate stage, the nonlinear
PID's large-error gain included: the rule is a constraint of the search)
and integral action (with the nonlinear gain), the friction per
unit mass, its pre-sliding distance, static and viscous parts, the first structural mode
and the command delay to what the paper measured
WITHOUT the observer (Figs. 4, 6 and 8), with scipy's differential evolution, prints the
objective per generation and the fit of every fact, and with ``--write`` stores the
result as the preset ``paper-calibrated`` (src/nanostage/presets/paper-calibrated.toml).
The observer's results are then predicted, not fitted: ``nanostage reproduce``.

    .venv/bin/python examples/10_calibrate_paper.py --workers 2 --write --generations 12
        [--population 3]

runs the search that wrote the preset: 416 evaluations of 8 short PID-only runs each
(216 s on two shared cores; the default 6 generations, 224 evaluations, stop while
the objective still falls, see docs/calibration.md). Without ``--search`` or ``--write``
it only checks the stored preset: it recomputes the search objective at the recorded
values (a few seconds) and prints it beside the recorded one.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from nanostage import presets
from nanostage.studies.calibration import PARAMETERS, calibrate, evaluate, fact_table

PRESET = Path(presets.__file__).with_name("paper-calibrated.toml")


def check(seed: int) -> int:
    """Recompute the search objective at the preset's recorded values."""
    import math

    record = presets.record("paper-calibrated")
    values = record["values"]
    x = [math.log(values[n]) if log else values[n] for n, _, _, log in PARAMETERS]
    total, terms = evaluate(x, seed)
    print(f"preset paper-calibrated: objective {total:.4g} (recorded {record['objective']:.4g})")
    for name, value in terms.items():
        if name != "total":
            print(f"  {name:16s} {value:.3g} (recorded {record['terms'][name]:.3g})")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--generations", type=int, default=6, help="DE generations (default 6)")
    parser.add_argument("--population", type=int, default=3, help="DE popsize (default 3)")
    parser.add_argument("--workers", type=int, default=None, help="processes (default: CPUs)")
    parser.add_argument("--seed", type=int, default=0, help="search and noise seed (default 0)")
    parser.add_argument("--search", action="store_true", help="run the search (default: check)")
    parser.add_argument(
        "--write", action="store_true", help=f"run the search and write {PRESET.name}"
    )
    args = parser.parse_args(argv)
    if not (args.search or args.write):
        return check(args.seed)
    cal = calibrate(
        generations=args.generations,
        population=args.population,
        seed=args.seed,
        workers=args.workers,
    )
    print(f"\n{cal.evaluations} evaluations, {cal.wall_time_s:.0f} s")
    print(
        f"objective {cal.objective:.4g}: "
        + ", ".join(f"{k} {v:.3g}" for k, v in cal.terms.items() if k != "total")
    )
    for name, value in cal.values.items():
        print(f"  {name:22s} {value:.4g}")
    print("\nfact (paper's figure)                         paper                  calibrated")
    for fact, paper, ours in fact_table(cal.facts):
        print(f"  {fact:44s} {paper:22s} {ours}")
    if args.write:
        stage, design = cal.stage_and_design()
        pid = {"bandwidth_hz": design.bandwidth_hz, **design.options()}
        argv_text = " ".join(shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
        command = f"python examples/10_calibrate_paper.py {argv_text}".strip()
        record = {
            "values": cal.values,
            "objective": cal.objective,
            "terms": {k: v for k, v in cal.terms.items() if k != "total"},
            "evaluations": cal.evaluations,
        }
        PRESET.write_text(presets.to_toml(stage, pid, command, record), encoding="utf-8")
        print(f"\nwrote {PRESET}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
