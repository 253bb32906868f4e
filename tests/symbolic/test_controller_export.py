"""Controller value and its C export: generated step + harness, valgrind clean, equal to the VM."""

import os
import shutil

import casadi as ca
import numpy as np
import pytest

from emcraft.symbolic import Controller, ModelError, SolverError, symbols
from emcraft.symbolic.codegen import export_controller, run_harness


def _controller():
    t = ca.SX.sym("t")
    z = symbols("x_hat v_hat")
    y = symbols("pos_meas")
    r = symbols("pos_ref")
    e = y[0] - z[0]
    z_next = ca.vertcat(z[0] + 0.1 * z[1] + 0.3 * e, z[1] + 0.1 * e + 1e-3 * ca.sin(t))
    u = -(z[0] - r[0]) - 1.5 * z[1]
    return Controller.build(
        "pd", t=t, z=z, y_meas=y, ref=r, z_next=z_next, u=u, out=e, T=0.1, z0=[0.1, 0.0],
        commands=["force_cmd"], diagnostics=["e_m"],
    )  # fmt: skip


UNITS = {"force_cmd": "N", "pos_meas": "m", "pos_ref": "m", "x_hat": "m", "v_hat": "m/s", "e_m": "m"}
NOTES = {"pos_meas": "along x_N", "pos_ref": "along x_N", "force_cmd": "along x_N", "*_hat": "prediction, x_N",
         "e_m": "model error, x_N"}  # fmt: skip


def test_controller_checks():
    c = _controller()
    assert c.commands == ("force_cmd",) and c.states == ("x_hat", "v_hat") and c.delay_steps == 1
    with pytest.raises(ModelError, match="z0: 3 values for 2 controller states"):
        Controller(c.name, c.step, c.T, np.zeros(3), c.states, c.measurements, c.references, c.commands, c.diagnostics)
    with pytest.raises(ModelError, match="sampling period"):
        Controller(c.name, c.step, -1.0, c.z0, c.states, c.measurements, c.references, c.commands, c.diagnostics)
    with pytest.raises(ModelError, match="output u has 1 elements, the names give 2"):
        Controller(c.name, c.step, c.T, c.z0, c.states, c.measurements, c.references, ("a", "b"), c.diagnostics)


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind not installed")
def test_export_harness_equals_vm_and_is_valgrind_clean(tmp_path):
    c = _controller()
    ex = export_controller(c, tmp_path, units=UNITS, notes=NOTES)
    header = ex.io_header.read_text()
    assert "PD_STEP_OUT_U_FORCE_CMD 0 /* force_cmd [N]" in header and "along x_N" in header
    n = 400
    tt = np.arange(n) * c.T
    rows = np.column_stack([tt, np.sin(tt), np.cos(0.3 * tt)])
    got = run_harness(ex, rows, valgrind=True)
    z = c.z0.copy()
    ref = []
    for row in rows:
        zn, u, o = (np.asarray(v).ravel() for v in c.step(row[0], z, row[1:2], row[2:3]))
        ref.append(np.r_[row[0], u, o, zn])
        z = zn
    ref = np.array(ref)
    rel = np.max(np.abs(got - ref) / np.maximum(np.abs(ref), 1e-12))
    assert rel <= 1e-14


def test_every_signal_needs_a_unit_and_a_frame(tmp_path):
    c = _controller()
    with pytest.raises(ModelError, match=r"no unit for 2 signal\(s\) \['v_hat', 'e_m'\].*no frame/meaning for 1"):
        export_controller(c, tmp_path, units={k: v for k, v in UNITS.items() if k not in ("v_hat", "e_m")},
                          notes={k: v for k, v in NOTES.items() if k != "pos_ref"})  # fmt: skip
    assert not list(tmp_path.glob("*.c"))  # refused before any file is written
    ex = export_controller(c, tmp_path, units=UNITS | {"*_hat": "rad"}, notes=NOTES)  # exact names win over globs
    header = ex.io_header.read_text()
    assert "[?]" not in header and "x_hat [m] prediction, x_N" in header and "v_hat [m/s]" in header


def test_generated_c_is_wextra_clean_and_sanitizer_clean(tmp_path):
    """-Wall -Wextra -Werror on the generated step (the wrapper silences only -Wunused-parameter), and the
    ASan/UBSan harness equals the -O2 harness, including on NaN/Inf input rows."""
    from emcraft.symbolic.codegen import gcc, generate_c

    c = _controller()
    c_file, _ = generate_c(c.step, "raw", tmp_path / "raw")
    with pytest.raises(SolverError, match="unused parameter"):  # why the wrapper exists
        gcc([c_file], tmp_path / "raw.o", flags=("-c", "-Wall", "-Wextra", "-Werror"), libs=())
    ex = export_controller(c, tmp_path, units=UNITS, notes=NOTES, sanitize=True)
    rows = np.column_stack([np.arange(50) * 0.1, np.sin(np.arange(50)), np.ones(50)])
    rows[10, 1], rows[11, 2] = np.nan, np.inf
    a = run_harness(ex, rows)
    b = run_harness(ex, rows, sanitize=True)
    np.testing.assert_array_equal(a, b)


def test_runs_without_valgrind(tmp_path, monkeypatch):
    """With valgrind absent the sanitizer path works and the valgrind request names the alternative."""
    import emcraft.symbolic.codegen as cg

    c = _controller()
    ex = export_controller(c, tmp_path, units=UNITS, notes=NOTES, sanitize=True)
    monkeypatch.setenv(
        "PATH", ":".join(p for p in os.environ["PATH"].split(":") if not os.path.exists(f"{p}/valgrind"))
    )
    assert not cg.valgrind_available()
    rows = np.column_stack([np.arange(5) * 0.1, np.zeros(5), np.zeros(5)])
    assert run_harness(ex, rows, sanitize=True).shape == (5, 1 + 1 + 1 + 2)
    with pytest.raises(SolverError, match="valgrind not found.*sanitize=True") as e:
        run_harness(ex, rows, valgrind=True)
    assert e.value.status == "no-valgrind"
