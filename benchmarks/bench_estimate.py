"""Friction estimate over the EMPS log: filter + RTS smoother, warm, against the 0.5 s target.

Measured in this run, on this machine, best of 7 after a warm-up (compilation or the
numba cache load happen outside the timing):

1. filter + smoother (``rts_smoother``) over the 24,841-sample EMPS log, the quantity the
   target is set on (``nanostage.identify.estimate`` with a given observer configuration);
2. the whole ``nanostage.identify.estimate`` including the maximum-likelihood tuning of the
   observer from the log;
3. IDIM-LS over the same log.

Data: ``$NANOSTAGE_DATA/emps/DATA_EMPS.mat`` (default ``../shared/data`` beside the
repository) or the path given as the first argument; without it the script says so and
exits 0.

Run: ``.venv/bin/python benchmarks/bench_estimate.py [path/to/DATA_EMPS.mat]``
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

TARGET_S = 0.5
ROOT = Path(__file__).resolve().parents[1]


def _path() -> Path:
    if len(sys.argv) > 1:
        return Path(sys.argv[1])
    data = Path(os.environ.get("NANOSTAGE_DATA", ROOT / ".." / "shared" / "data"))
    return data / "emps" / "DATA_EMPS.mat"


def best_of(fn, repeats: int = 7) -> float:
    fn()  # warm-up
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    path = _path()
    if not path.is_file():
        print(f"EMPS data not found at {path}: nothing measured (give the path as argument)")
        return
    from nanostage.identify import estimate, idim_ls
    from nanostage.io import load_log

    log = load_log(path, position_column="qm", force_column="vir", force_scale="gtau")
    mass = idim_ls(log).mass
    config = estimate(log, mass).config
    fs = best_of(lambda: estimate(log, mass, observer_config=config))
    full = best_of(lambda: estimate(log, mass), repeats=3)
    idim = best_of(lambda: idim_ls(log))
    print(f"EMPS log: {log.n_samples} samples at {1 / log.period:g} Hz")
    print(
        f"{'filter + RTS smoother (warm)':<38} {fs * 1e3:8.1f} ms  "
        f"{fs / TARGET_S:6.3f} of the {TARGET_S:g} s target"
    )
    print(
        f"{'estimate incl. ML observer tuning':<38} {full * 1e3:8.1f} ms  "
        f"{full / TARGET_S:6.3f} of the target"
    )
    print(f"{'IDIM-LS':<38} {idim * 1e3:8.1f} ms")


if __name__ == "__main__":
    main()
