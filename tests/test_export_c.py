"""The C export (``nanostage export-c``) against the compiled loop it was generated from.

The reference is the loop itself: a closed-loop trace of :func:`nanostage.simulate`
(reference, measured position and the command after the DAC, one row per control period,
``sim/_loop.py``) is fed through the generated ``ns_controller_step``, compiled with the
system C compiler, and the commands are compared. The pre-DAC command, which the trace
does not hold, comes from replaying the loop's own controller kernels
(``compensators._kernels.step``, ``control._kernels.pid_step``, ``sim._loop.quantize``)
on the same samples; that replay reproduces the trace's commands exactly, which shows it
is the loop's controller.

Why bit equality can hold and is what is asserted below the 1e-12 bound: the C does the
kernels' operations in their order, IEEE double, no reassociation (C99, no -ffast-math)
and no fused multiply-add (-std=c99 sets -ffp-contract=off in GCC; x86-64 without -march
has no FMA). A DAC rounding boundary (u_cmd / lsb + 1/2 on an integer) is where a
1-ulp difference of the pre-DAC command would flip one LSB (6.1e-5 A, far above 1e-12
relative); equal pre-DAC commands cannot flip it.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from nanostage import PID, KalmanFrictionObserver, Stage, simulate, sine
from nanostage.cli import main
from nanostage.compensators import ModelFeedforward, ObserverConfig, registered
from nanostage.compensators import _kernels as ck
from nanostage.compensators._kernels import kalman as kk
from nanostage.control import _kernels as pk
from nanostage.export import generate_c, supported_compensators
from nanostage.friction import Coulomb, LuGre
from nanostage.sim import _loop

ROOT = Path(__file__).resolve().parents[1]
CC = shutil.which("cc")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler `cc` on PATH")
CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]

#: 16 s of the headline run (0.5 Hz / 2000 nm sine, default stage): 100,001 periods
DURATION_S = 16.0

# driver: reads x0 then (reference, its velocity and acceleration, position) rows as
# float64, writes per step (u after the DAC, u_cmd before it, F_hat, innovation, NIS);
# with -DDUMP_KALMAN first the observer's initial scaled x and P
DRIVER = r"""
#include <stdio.h>
#include "nanostage_controller.h"

int main(int argc, char **argv)
{
    ns_controller c;
    double x0, in[4], out[5];
    FILE *fi, *fo;
    if (argc != 3) {
        return 2;
    }
    fi = fopen(argv[1], "rb");
    fo = fopen(argv[2], "wb");
    if (fi == NULL || fo == NULL || fread(&x0, sizeof x0, 1, fi) != 1) {
        return 1;
    }
    ns_controller_init_at(&c, x0);
#ifdef DUMP_KALMAN
    {
        int i;
        for (i = 0; i < 4; ++i) {
            double v = (double)c.kalman.x[i];
            fwrite(&v, sizeof v, 1, fo);
        }
        for (i = 0; i < 16; ++i) {
            double v = (double)c.kalman.P[i];
            fwrite(&v, sizeof v, 1, fo);
        }
    }
#endif
    while (fread(in, sizeof in[0], 4, fi) == 4) {
        out[0] = ns_controller_step_ref(&c, in[0], in[1], in[2], in[3]);
        out[1] = (double)c.u_cmd;
        out[2] = (double)c.f_hat;
        out[3] = (double)c.innovation;
        out[4] = (double)c.nis;
        fwrite(out, sizeof out[0], 5, fo);
    }
    fclose(fi);
    fclose(fo);
    return 0;
}
"""


def _compile(folder: Path, files: dict[str, str], *, kalman: bool) -> Path:
    for name, text in files.items():
        (folder / name).write_text(text)
    (folder / "driver.c").write_text(DRIVER)
    exe = folder / "driver"
    flags = [*CFLAGS, *(["-DDUMP_KALMAN"] if kalman else [])]
    subprocess.run(
        [CC, *flags, "driver.c", "nanostage_controller.c", "-o", str(exe), "-lm"],
        cwd=folder,
        check=True,
        capture_output=True,
        text=True,
    )
    return exe


def _run_c(exe: Path, x0: float, ref: np.ndarray, y: np.ndarray, kalman: bool, va=None):
    """The compiled controller on the samples; ``va``: the reference's (velocity,
    acceleration) rows (zeros if None)."""
    src = exe.parent / "in.bin"
    dst = exe.parent / "out.bin"
    va = np.zeros((ref.size, 2)) if va is None else va
    np.concatenate(([x0], np.column_stack((ref, va, y)).ravel())).tofile(src)
    subprocess.run([str(exe), str(src), str(dst)], check=True)
    out = np.fromfile(dst)
    head = 20 if kalman else 0
    return out[:head], out[head:].reshape(-1, 5)


def _derivatives(stage: Stage, trajectory, comp, n: int) -> np.ndarray:
    """What the loop hands the compensator (sim/_runner.py ``Run.derivatives``): the
    trajectory's exact velocity and acceleration at the control instants ``k / rate`` for
    a compensator with ``uses_reference``, zeros otherwise."""
    if comp is None or not comp.uses_reference:
        return np.zeros((n, 2))
    _, v, a, _ = trajectory.at(np.arange(n) / stage.control_rate)
    return np.column_stack((v, a))


def _replay(stage: Stage, pid: PID, comp, ref: np.ndarray, y: np.ndarray, va):
    """The loop's controller kernels on the trace: rows (u, u_cmd, F_hat, innovation,
    NIS), and the compensator's state at the end."""
    code, cp, cs = (ck.NONE, np.zeros(0), np.zeros(0)) if comp is None else comp.pack(ref[0])
    pp, ps = pid.pack(stage.control_period), np.zeros(pk.N_STATES)
    lsb, i_max, u_max = stage.current_lsb, stage.current_limit, pid.output_limit
    cout = np.zeros(ck.N_OUT)
    out = np.empty((ref.size, 5))
    u = 0.0
    for k in range(ref.size):
        u_ff = ck.step(code, cp, cs, u, y[k], va[k, 0], va[k, 1], cout)
        u_cmd = pk.pid_step(pp, ps, ref[k] - y[k], u_ff, u_max)
        u = min(max(_loop.quantize(u_cmd, lsb), -i_max), i_max)
        out[k] = (u, u_cmd, cout[ck.OUT_FHAT], cout[ck.OUT_INNOV], cout[ck.OUT_NIS])
    return out, cs


def _relative(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a - b| / |b| per sample, 0 where both are 0 (inf where only b is)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.abs(a - b) / np.abs(b)
    return np.where(a == b, 0.0, r)


@pytest.fixture(scope="module")
def headline():
    """Default stage, 0.5 Hz / 2000 nm sine over 16 s (the headline run of the paper)."""
    stage = Stage.default()
    ref = sine(2e-6, 0.5, DURATION_S, stage.control_rate)
    return stage, PID.for_stage(stage), ref


def _lugre_feedforward(stage: Stage) -> ModelFeedforward:
    """The feedforward on a nominal LuGre model of ``stage``'s friction (its Coulomb,
    static, Stribeck and viscous values, 2 µm of bristle travel to Coulomb; the
    benchmark's LuGre stage) while the plant stays GMS: the model is not the plant."""
    g = stage.friction
    lugre = LuGre(
        bristle_stiffness=g.coulomb_force / 2e-6,
        bristle_damping=float(np.sqrt(g.coulomb_force / 2e-6)),
        viscous_coefficient=g.viscous_coefficient,
        coulomb_force=g.coulomb_force,
        static_force=g.static_force,
        stribeck_velocity=g.stribeck_velocity,
    )
    return ModelFeedforward(stage.mass, stage.force_constant, stage.control_period, lugre)


COMPENSATORS = {
    "none": lambda s: None,
    "kalman-constant-R": lambda s: KalmanFrictionObserver.paper(s),
    "kalman-velocity-scaled-R": lambda s: KalmanFrictionObserver.paper(s, adaptive=True),
    # the registry's default designs of the other exported kinds
    **{
        kind: registered()[kind].for_stage
        for kind in (
            "kalman-reference",
            "kalman-mehra",
            "kalman-sage-husa",
            "dob",
            "eso",
            "feedforward",
            "feedforward+kalman",
        )
    },
    "feedforward-lugre": _lugre_feedforward,
}


@needs_cc
@pytest.mark.parametrize(
    "name, nonlinear", [*((name, False) for name in COMPENSATORS), ("kalman-constant-R", True)]
)
def test_float64_export_is_the_loop_controller(name, nonlinear, headline, tmp_path):
    """Every compensator and R law the export supports, >= 100,000 periods of a noisy
    closed-loop trace (sim/_loop.py, the reference): the C command after the DAC within
    1e-12 relative of the trace's (here: equal), the pre-DAC command, F_hat, the
    innovation and its NIS equal to the loop kernels' replay (and to the trace), the
    initial observer state equal to ``KalmanFrictionObserver.pack(x0)``. The
    reference-scaled law gets the trajectory's exact velocity, as the loop does
    (sim/_runner.py). The laws are exercised on this run: the reference speed doubles R
    at the peaks; Mehra's window (2000 innovations) fills and its estimate leaves the
    prior R; Sage-Husa's estimate leaves it too. ``nonlinear``: the PID's error-dependent gain
    ``g(e) = 1 + alpha (1 - sech(e / e0))`` (Su, Sun & Duan 2005) with ``e0`` of a few nm,
    so that g(e) varies over the run."""
    stage, pid, ref = headline
    if nonlinear:
        pid = PID.for_stage(stage, nonlinear_gain=1.0, nonlinear_width=2e-9)
    comp = COMPENSATORS[name](stage)
    run = simulate(stage, ref, pid, comp, seed=3)
    assert run.stable and run.t.size >= 100_000
    r, y, u_trace = run.reference, run.measured_position, run.current
    if nonlinear:  # g(e) left 1: 5 % of the periods above 1.1 (measured: up to 1.99)
        g = 2.0 - 1.0 / np.cosh((r - y) / pid.nonlinear_width)
        assert np.mean(g > 1.1) > 0.01
    kalman = isinstance(comp, KalmanFrictionObserver)
    exe = _compile(tmp_path, generate_c(stage, pid, comp), kalman=kalman)
    x0 = float(r[0])
    va = _derivatives(stage, ref, comp, r.size)
    head, c_out = _run_c(exe, x0, r, y, kalman, va)
    py, s_end = _replay(stage, pid, comp, r, y, va)
    # the replay is the loop's controller: the trace's commands, exactly
    np.testing.assert_array_equal(py[:, 0], u_trace)
    # the bound, then what holds: the same numbers
    assert np.max(_relative(c_out[:, 0], u_trace)) <= 1e-12
    np.testing.assert_array_equal(c_out[:, 0], u_trace)
    np.testing.assert_array_equal(c_out[:, 1], py[:, 1])
    np.testing.assert_array_equal(c_out[:, 2], run.friction_estimate)
    np.testing.assert_array_equal(c_out[:, 3], run.innovation)
    np.testing.assert_array_equal(c_out[:, 4], run.nis)
    np.testing.assert_array_equal(c_out[:, 2:], py[:, 2:])
    # not a trivial trace: the command crossed hundreds of DAC levels (the +-26 mA of
    # this run are 850 levels of 61 µA)
    assert np.unique(u_trace).size > 500
    law = comp.r_schedule if kalman else None
    r_base = comp.pack(x0)[1][kk.P_R + kk.R_BASE] if kalman else None
    if name == "kalman-reference":  # ReferenceScaledR.factor (schedules.py) at the peak
        assert law.factor(np.max(np.abs(va[:, 0]))) > 1.05
    if name in ("kalman-mehra", "kalman-sage-husa"):  # R_k of the last step, not the prior
        r_last = s_end[kk.S_R + kk.RS_R]
        assert r_last > 0.0 and abs(r_last / r_base - 1.0) > 0.05
    if comp is not None and not kalman:  # DOB, ESO, feedforward: a friction estimate
        assert np.max(np.abs(run.friction_estimate)) > 0.05
    if kalman:
        _, _, s0 = comp.pack(x0)
        np.testing.assert_array_equal(head, s0[:20])
        # ns_controller_init_at away from 0: the state of pack(x0), to the bit
        x1 = 1.2345678e-3
        head, _ = _run_c(exe, x1, r[:0], y[:0], kalman)
        np.testing.assert_array_equal(head, comp.pack(x1)[2][:20])


#: documented bounds of the float32 export on the headline run (docs/export.md), fed with
#: the float64 loop's samples: the command within 4 DAC steps (244 µA, 1.3 % of the rms
#: command) and F_hat within 2 mN (1 % of the stage's Coulomb force) of the float64 loop at
#: every period. Measured: 2 LSB and 0.68 mN (twice the margin: another seed or compiler
#: rounds differently)
FLOAT32_MAX_LSB = 4.0
FLOAT32_MAX_FHAT_N = 2e-3


@needs_cc
def test_float32_export_error_on_the_headline_run(headline, tmp_path):
    """The float32 export against the float64 one on the same closed-loop trace (the
    constant-R observer, the paper's headline configuration): measured and bounded;
    the float32 filter stays finite (its scaled values lie far inside float32's range)."""
    stage, pid, ref = headline
    comp = KalmanFrictionObserver.paper(stage)
    run = simulate(stage, ref, pid, comp, seed=3)
    r, y = run.reference, run.measured_position
    exe = _compile(tmp_path, generate_c(stage, pid, comp, precision="float32"), kalman=True)
    _, c32 = _run_c(exe, float(r[0]), r, y, True)
    assert np.all(np.isfinite(c32))
    lsb = stage.current_lsb
    du = np.abs(c32[:, 0] - run.current) / lsb
    dcmd = np.abs(c32[:, 1] - _replay(stage, pid, comp, r, y, np.zeros((r.size, 2)))[0][:, 1])
    dF = np.abs(c32[:, 2] - run.friction_estimate)
    print(
        f"\nfloat32 export, {r.size} periods: command max {du.max():.3g} LSB "
        f"({du.max() * lsb:.3g} A), {np.mean(du > 0) * 100:.3g} % of periods off; pre-DAC "
        f"max {dcmd.max():.3g} A (rms command {np.sqrt(np.mean(run.current**2)):.3g} A); "
        f"F_hat max {dF.max():.3g} N"
    )
    assert du.max() <= FLOAT32_MAX_LSB
    assert dF.max() <= FLOAT32_MAX_FHAT_N


def test_velocity_scaled_law_is_exercised(headline):
    """The adaptive law is not the constant one on this run: R_k left R (the predicted
    speed reaches 2 pi 0.5 Hz 2 µm = 6.3 µm/s, R x 1.1 by VelocityScaledR.factor), so the
    two exports differ; the float64 test above then checks the law's own arithmetic."""
    stage, pid, _ = headline
    law = KalmanFrictionObserver.paper(stage, adaptive=True).r_schedule
    assert law.factor(2 * np.pi * 0.5 * 2e-6) > 1.05
    a = generate_c(stage, pid, KalmanFrictionObserver.paper(stage, adaptive=True))
    b = generate_c(stage, pid, KalmanFrictionObserver.paper(stage))
    assert a["nanostage_controller.c"] != b["nanostage_controller.c"]


@needs_cc
def test_generated_c_is_free_standing(headline, tmp_path):
    """C99 with <math.h> only, no dynamic memory, no static or global variables, for
    every supported kind (compiled with -Werror): the object file
    defines only the API's functions (nm lists no data symbols); ``ns_controller_step``
    exists only where the compensator reads no reference velocity."""
    stage, pid, _ = headline
    kinds = registered()
    for kind in supported_compensators():
        comp = None if kind == "none" else kinds[kind].for_stage(stage)
        # float64 of every kind also compiles (-Werror) in the equality test above
        for prec in (
            ("float64", "float32") if kind in ("kalman", "kalman-reference") else ("float32",)
        ):
            files = generate_c(stage, pid, comp, precision=prec)
            src = files["nanostage_controller.c"]
            includes = [line for line in src.splitlines() if line.startswith("#include")]
            assert includes == ["#include <math.h>", '#include "nanostage_controller.h"']
            assert "#include" not in files["nanostage_controller.h"]
            for word in ("malloc", "calloc", "free(", "static const", "extern"):
                assert word not in src
            # the only statics are functions (static ns_real ns_NAME(...))
            statics = [line for line in src.splitlines() if line.startswith("static")]
            assert statics and all(line.startswith("static ns_real ns_") for line in statics)
            (tmp_path / "nanostage_controller.h").write_text(files["nanostage_controller.h"])
            (tmp_path / "nanostage_controller.c").write_text(src)
            obj = tmp_path / "c.o"
            subprocess.run(
                [CC, *CFLAGS, "-c", "nanostage_controller.c", "-o", str(obj)],
                cwd=tmp_path,
                check=True,
            )
            nm = shutil.which("nm")
            if nm is None:
                continue
            symbols = subprocess.run([nm, str(obj)], capture_output=True, text=True, check=True)
            defined = {
                line.split()[-1]: line.split()[-2]
                for line in symbols.stdout.splitlines()
                if len(line.split()) == 3
            }
            api = {"ns_controller_init", "ns_controller_init_at", "ns_controller_step_ref"}
            if comp is None or not comp.uses_reference:
                api.add("ns_controller_step")
            # T: code; no B/D/R/C data sections (globals, statics, constant tables)
            assert {k for k, t in defined.items() if t == "T"} == api, kind
            assert not {k for k, t in defined.items() if t in "BbDdCc"}, kind


def test_unsupported_compensator_is_refused(headline):
    """A compensator kind without an emitter: a ValueError naming it and the supported
    kinds (every registered kind has one); a feedforward on a friction model without a C
    form (here Coulomb): a ValueError naming the model and the supported ones."""
    stage, pid, _ = headline

    class Other:
        kind = "other"
        period = stage.control_period

    with pytest.raises(ValueError, match=r"'other'.*no C export; supported: none, kalman"):
        generate_c(stage, pid, Other())
    coulomb = ModelFeedforward(stage.mass, stage.force_constant, stage.control_period, Coulomb(0.2))
    with pytest.raises(ValueError, match=r"supports the LuGre and GMS .* got Coulomb"):
        generate_c(stage, pid, coulomb)
    assert set(supported_compensators()) == {"none", *registered()}
    with pytest.raises(ValueError, match="precision must be one of float64, float32"):
        generate_c(stage, pid, None, precision="float16")


def test_cli_export_c(tmp_path, capsys):
    """``nanostage export-c`` writes both files, whole; bad input is one line, exit 2,
    nothing written."""
    out = tmp_path / "ctl"
    assert main(["export-c", "--compensator", "kalman-adaptive", "--out", str(out)]) == 0
    assert {"nanostage_controller.h", "nanostage_controller.c"} <= {p.name for p in out.iterdir()}
    stage = Stage.default()
    # what the CLI builds: the paper's tuning as an ObserverConfig (as `simulate` does)
    obs = ObserverConfig.paper(adaptive=True).build(
        stage.mass, stage.force_constant, stage.control_period
    )
    expected = generate_c(stage, PID.for_stage(stage), obs)
    assert (out / "nanostage_controller.c").read_text() == expected["nanostage_controller.c"]
    capsys.readouterr()
    bad = tmp_path / "bad"
    assert main(["export-c", "--compensator", "dahl", "--out", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("nanostage: error: --compensator") and "dahl" in err
    assert "kalman-adaptive" in err and "\n" not in err
    assert main(["export-c", "--precision", "float16", "--out", str(bad)]) == 2
    assert main(["export-c", "--bandwidth-hz", "1e6", "--out", str(bad)]) == 2
    assert not bad.exists()
    # the other kinds: their registry design (Compensator.for_stage), each choice once
    for kind in ("kalman-reference", "kalman-mehra", "dob", "eso", "feedforward+kalman"):
        out = tmp_path / kind
        assert main(["export-c", "--compensator", kind, "--out", str(out)]) == 0
        expected = generate_c(stage, PID.for_stage(stage), registered()[kind].for_stage(stage))
        assert (out / "nanostage_controller.c").read_text() == expected["nanostage_controller.c"]
    capsys.readouterr()
    main(["export-c", "--compensator", "nope", "--out", str(bad)])
    listed = capsys.readouterr().err.split("supported: ")[1].strip().split(", ")
    assert len(listed) == len(set(listed)) and "eso" in listed


@needs_cc
def test_example_harness(tmp_path):
    """examples/c_harness: build as its README says, run on a short CSV; the commands are
    those of the Python loop's controller replayed on the same samples."""
    harness = ROOT / "examples" / "c_harness"
    stage = Stage.default()
    pid = PID.for_stage(stage)
    comp = KalmanFrictionObserver.paper(stage)
    assert main(["export-c", "--out", str(tmp_path / "gen")]) == 0
    shutil.copy(harness / "main.c", tmp_path / "main.c")
    exe = tmp_path / "harness"
    # the README's command
    subprocess.run(
        [CC, *CFLAGS, "-Igen", "main.c", "gen/nanostage_controller.c", "-o", str(exe), "-lm"],
        cwd=tmp_path,
        check=True,
    )
    run = simulate(stage, sine(2e-6, 0.5, 0.05, stage.control_rate), pid, comp, seed=1)
    r, y = run.reference, run.measured_position
    rows = "\n".join(f"{a!r},{b!r}" for a, b in zip(r.tolist(), y.tolist(), strict=True))
    (tmp_path / "in.csv").write_text("reference_m,position_m\n" + rows + "\n")
    done = subprocess.run(
        [str(exe), str(tmp_path / "in.csv")], capture_output=True, text=True, check=True
    )
    lines = done.stdout.split()
    assert lines[0] == "command_A"
    np.testing.assert_array_equal(np.array(lines[1:], dtype=float), run.current)


def test_reference_kind_has_no_two_argument_step(headline):
    """A compensator that reads the reference velocity (``uses_reference``: the
    reference-scaled R law) exports ``ns_controller_step_ref`` only: a caller of the
    two-argument step, which passes velocity 0, fails to compile instead of running a
    different law. The others keep ``ns_controller_step`` as the step with 0 and 0."""
    stage, pid, _ = headline
    ref_kind = registered()["kalman-reference"].for_stage(stage)
    assert ref_kind.uses_reference
    files = generate_c(stage, pid, ref_kind)
    for text in files.values():
        assert "ns_controller_step_ref(" in text and "ns_controller_step(" not in text
    files = generate_c(stage, pid, registered()["eso"].for_stage(stage))
    assert (
        "return ns_controller_step_ref(c, reference_m, 0.0, 0.0, position_m);"
        in (files["nanostage_controller.c"])
    )
