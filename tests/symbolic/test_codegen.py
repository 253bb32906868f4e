"""Code generation round trip: generate -> gcc -O2 -Wall -Werror -> load -> compare (docs/DESIGN.md test kind 4)."""

import casadi as ca
import numpy as np

from emcraft.symbolic import compile_function, discretize, round_trip
from emcraft.symbolic.attitude import dcm_from_quat
from emcraft.symbolic.codegen import max_relative_difference

from .test_model import msd


def test_model_step_round_trip():
    step = discretize(msd(), 0.1, "rk4", substeps=3).F
    assert round_trip(step, n_samples=30) <= 1e-14


def test_attitude_function_round_trip():
    q = ca.SX.sym("q_BN", 4)
    f = ca.Function("dcm_BN", [q], [dcm_from_quat(q)])
    assert round_trip(f) <= 1e-14


def test_compiled_mapaccum_equals_vm(tmp_path):
    step = discretize(msd(), 0.1, "rk4").F
    s = [ca.SX.sym(step.name_in(k), step.sparsity_in(k)) for k in range(5)]
    g = ca.Function("g", [s[1], s[0], s[2], s[3], s[4]], [step(*s)])
    acc = g.mapaccum("acc", 50)
    comp = compile_function(acc, out_dir=tmp_path)
    assert comp.c_file.exists() and comp.h_file.exists()
    rng = np.random.default_rng(1)
    args = [rng.standard_normal(acc.size_in(k)) for k in range(5)]
    ref = np.asarray(acc(*args))
    got = np.asarray(comp.function(*args))
    assert max_relative_difference(ref, got, 1e-12) <= 1e-14
