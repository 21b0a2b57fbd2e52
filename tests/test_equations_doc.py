"""docs/equations.md: current with derive/printing.py, and its printed forms are the equations
the compiled model integrates (evaluated at random states with random parameters)."""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from conftest import random_params, random_state
from derive import hand as hd
from derive import printing as pr
from tripfinger.config.state import R_from_quat

N_STATES = 5
TOL = 1e-12          # the printed forms are evaluated in floating point: rounding only


def test_equations_md_is_current():
    text = pr.OUT.read_text(encoding="utf-8")
    assert text == pr.document(), "docs/equations.md is stale: run `make equations`"


def _num(e, subs) -> np.ndarray:
    e = e.xreplace(subs)
    e = e.doit() if hasattr(e, "doit") else e
    return np.array(sp.Matrix(e) if isinstance(e, sp.MatrixBase) or getattr(e, "is_Matrix", False)
                    else [[e]], dtype=float)


def _close(a, b):
    a, b = np.asarray(a, float).ravel(), np.asarray(b, float).ravel()
    scale = max(np.abs(a).max(), np.abs(b).max(), 1e-300)
    assert np.abs(a - b).max() <= TOL * scale, (a, b)


@pytest.fixture(scope="module")
def states(model3):
    rng = np.random.default_rng(17)
    out = []
    for _ in range(N_STATES):
        prm = random_params(rng)
        x, p = random_state(model3, prm, rng, consistent=False)
        out.append((prm, x, p))
    return out


def _substitutions(model, prm, x, p):
    """Every abstract symbol of derive/printing.py → its value in the compiled model."""
    kin = model.kinematics(x, p)
    y = model.outputs_of(x, p)
    R = R_from_quat(x[model.state["object.quat"].slice])
    M = sp.ImmutableMatrix
    subs = {pr.R_AXIS[a]: M(R[:, k]) for k, a in enumerate("XYZ")}
    subs.update({pr.XD: M(x[model.state["object.xd"].slice]), pr.R_MAT: M(R),
                 pr.OMEGA_VEC: M(x[model.state["object.w"].slice]),
                 pr.I_OBJ: M(np.asarray(prm.object.I)), pr.M_OBJ: prm.object.m,
                 pr.F_D: prm.block("control.f_d"), pr.SIGMA_R: sum(prm.finger(f).r for f in model.fingers),
                 pr.X_M: M(sum(kin[f"x0_{f}"] for f in model.fingers) / 3)})
    subs.update(dict(zip(pr.OMEGA, x[model.state["object.w"].slice])))
    fingers = {}
    for f in hd.shipped("three_finger").fingers:
        s = pr.finger_symbols(f)
        fp = prm.finger(f.name)
        dr = float(y[model.outputs[f"delta_r_{f.name}"].slice][0])
        subs.update({
            s.qd: M(x[model.state[f"{f.name}.qd"].slice]), s.J0: M(kin[f"J0_{f.name}"]),
            s.JOmega: M(kin[f"JOmega_{f.name}"]), s.x0: M(kin[f"x0_{f.name}"]),
            s.H: M(kin[f"H_{f.name}"]), s.C: M(np.asarray(fp.C)),
            s.Gamma: M(np.asarray(fp.Gamma_N)),
            s.N_hat: M(x[model.state[f"{f.name}.N_hat"].slice]),
            s.r: fp.r, s.k: fp.k, s.dr: dr, s.rho: fp.r - dr,
            s.face_distance: prm.object.block(f.face.distance),
        })
        for a, c in s.coords.items():
            subs[c] = float(y[model.outputs[f"{a}_{f.name}"].slice][0])
        fingers[f.name] = s
    return subs, fingers, kin, y


def test_printed_rows_are_the_generated_constraint_matrix(model3, states):
    nv = sum(model3.dof.values()) + 6
    for prm, x, p in states:
        subs, fingers, kin, _ = _substitutions(model3, prm, x, p)
        col, k = 0, 0
        for f in hd.shipped("three_finger").fingers:
            n = f.dof
            for row in pr.rolling_rows(f, fingers[f.name]):
                printed = np.zeros(nv)
                printed[col:col + n] = _num(row.q, subs).ravel()
                printed[nv - 6:nv - 3] = _num(row.x, subs).ravel()
                printed[nv - 3:] = _num(row.w, subs).ravel()
                _close(printed, kin["A"][k])
                k += 1
            col += n


def test_printed_control_energy_and_adaptive_law_are_the_generated_ones(model3, states):
    for prm, x, p in states:
        subs, fingers, kin, y = _substitutions(model3, prm, x, p)
        terms = model3.function("terms").call({"x": x, "p": p})
        xdot = model3.c_rhs(x, p)
        fs = list(fingers.values())
        for name, s in fingers.items():
            u, N_dot = pr.control(s)
            _close(_num(u, subs), np.asarray(terms[f"u_{name}"]))
            _close(_num(N_dot, subs), xdot[model3.state[f"{name}.N_hat"].slice])
        out = lambda k: float(y[model3.outputs[k].slice][0])  # noqa: E731
        phi, V_N, _ = pr.energy(fs)
        _close(_num(pr.kinetic_energy(fs), subs), out("K"))
        _close(_num(pr.potential(fs), subs), out("P"))
        _close(_num(phi, subs), out("phi"))
        _close(_num(V_N, subs), out("V_N"))
