"""Example 4: identify a real stage, the EMPS benchmark, and check the friction observer on it.

Loads ``DATA_EMPS.mat`` (force ``tau = gtau * vir``), identifies mass, viscous and Coulomb
friction and the offset by IDIM-LS on the first half and cross-validates on the second,
compares with the published reference values, fits Stribeck, LuGre and GMS, and compares
the observer's friction with the reference model's in the constant-velocity phases.
Writes ``emps-identification/`` (identification.json, stage.toml, report.html, figures).

The data folder is the first argument, else ``$NANOSTAGE_DATA``, else ``../shared/data``
beside the repository; without the data the example says so and stops.

Run: ``python examples/04_emps_identification.py [DATA_DIR]``
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

PUBLISHED = {
    "mass_kg": 95.1089,
    "viscous_n_s_per_m": 203.5034,
    "coulomb_force_n": 20.3935,
    "offset_n": -3.1648,
}


def data_file() -> Path:
    if len(sys.argv) > 1:
        root = Path(sys.argv[1])
    else:
        default = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
        root = Path(os.environ.get("NANOSTAGE_DATA", default))
    return root / "emps" / "DATA_EMPS.mat"


def main() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from nanostage.identify import (
        estimate,
        identify,
        idim_ls,
        zero_phase_derivatives,
    )
    from nanostage.identify.figures import plot_idim, plot_stribeck, plot_validation
    from nanostage.identify.report import write_identification_report
    from nanostage.io import atomic_write_text, load_log, staged_directory

    path = data_file()
    if not path.is_file():
        print(f"EMPS data not found at {path}; pass its folder as the first argument")
        return
    log = load_log(
        path, position_column="qm", force_column="vir", reference_column="qg", force_scale="gtau"
    )

    # 1. IDIM-LS on the whole log against the published values
    idim = idim_ls(log)
    print(f"IDIM-LS (cutoff {idim.cutoff_hz:.1f} Hz, noise-floor rule):")
    print(f"  {'parameter':<20} {'nanostage':>11} {'std err':>9} {'published':>10} {'error':>9}")
    for key, ref in PUBLISHED.items():
        got = idim.values[key]
        err = f"{100 * (got - ref) / abs(ref):+.2f} %"
        print(f"  {key:<20} {got:11.4f} {idim.std_errors[key]:9.4f} {ref:10.4f} {err:>9}")

    # 2. the observer against the reference model where the velocity is constant
    est = estimate(log, idim.mass)
    _, dq, _ = zero_phase_derivatives(log.position, log.period, idim.cutoff_hz)
    p = PUBLISHED
    reference = p["viscous_n_s_per_m"] * dq + p["coulomb_force_n"] * np.sign(dq) + p["offset_n"]
    cv = est.constant_velocity()
    print(f"observer vs reference model, {cv.sum()} constant-velocity samples:")
    for name, F in (("observer", est.friction_filtered), ("smoother", est.friction_smoothed)):
        corr = np.corrcoef(F[cv], reference[cv])[0, 1]
        rms = np.sqrt(np.mean((F[cv] - reference[cv]) ** 2))
        print(f"  {name:<9} correlation {corr:.4f}, RMS difference {rms:.2f} N")

    # 3. identification on the first half, inverse-dynamics validation on the second
    first, second = log.split(0.5)
    ident = identify(first, validation_log=second)
    print("cross-validation on the second half (predicted vs measured force):")
    for name, val in ident.validations.items():
        rel = 100 * val.relative_error
        print(f"  {name:<16} RMS error {val.rms_error:.3f} N, relative {rel:.2f} %")

    out = Path("emps-identification")
    figures = {
        "IDIM-LS": ("idim.png", plot_idim(ident.idim)),
        "Friction vs velocity": ("stribeck.png", plot_stribeck(ident.estimate, ident.fits)),
        "Cross-validation": ("validation.png", plot_validation(ident.validations)),
    }
    with staged_directory(out) as stage_dir:
        atomic_write_text(stage_dir / "identification.json", ident.to_json())
        ident.stage("lugre").to_toml(stage_dir / "stage.toml")
        for fname, fig in figures.values():
            fig.savefig(stage_dir / fname, dpi=100)
        written = {caption: stage_dir / fname for caption, (fname, _) in figures.items()}
        write_identification_report(stage_dir / "report.html", ident, written, "lugre")
    for _, fig in figures.values():
        plt.close(fig)
    print(f"wrote {out}/identification.json, stage.toml, report.html and figures")


if __name__ == "__main__":
    main()
