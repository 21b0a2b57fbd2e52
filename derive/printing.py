"""The model's equations at the paper's level of abstraction, printed by SymPy as LaTeX.

`make equations` (python -m derive.printing) writes docs/equations.md. The generated C is
built from fully expanded expressions (equations.py); here the same equations are built
from abstract symbols — J_0j, J_Ωj, r_X, q̇_j as matrix symbols, Δr_j, Y_i, … as scalars —
so that they read like the paper. The rolling rows are not typed in: they are derived
below from the contact coordinates (11) and the rolling velocity (8)–(10), for each finger
of `hand.py`, by the same construction derive/constraints.py applies to the expanded
expressions. tests/test_equations_doc.py evaluates these printed forms with the compiled
model's numbers and keeps docs/equations.md current.

Object-frame vectors (ω, the contact offsets) have explicit components; world-frame vectors
stay abstract. The only identity used on them is (R a) × (R b) = R (a × b).
"""
from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import sympy as sp

from . import hand as hd

AXES = "XYZ"
SUB = {"index": "i", "middle": "m", "thumb": "t"}
OUT = Path(__file__).resolve().parents[1] / "docs" / "equations.md"


def bold(name: str) -> str:
    return rf"\boldsymbol{{{name}}}"


@dataclass(frozen=True)
class FingerSymbols:
    """The abstract symbols of one finger j."""

    j: str
    n: int
    qd: sp.MatrixSymbol          # q̇_j
    J0: sp.MatrixSymbol          # J_0j
    JOmega: sp.MatrixSymbol      # J_Ωj
    x0: sp.MatrixSymbol          # x_0j
    H: sp.MatrixSymbol
    C: sp.MatrixSymbol
    Gamma: sp.MatrixSymbol
    N_hat: sp.MatrixSymbol
    r: sp.Symbol
    k: sp.Symbol                 # fingertip stiffness k_j
    dr: sp.Symbol                # Δr_j
    dr_dot: sp.Symbol            # Δṙ_j
    rho: sp.Symbol               # r_j − Δr_j, the rolling radius (one symbol)
    xi: sp.Symbol                # ξ_j
    eta: sp.Symbol               # η_j
    T: sp.Symbol                 # T_j
    face_distance: sp.Expr       # D_i, d, W_m, W_t or h/2
    coords: dict[str, sp.Symbol]  # contact coordinates (11) by object axis


def finger_symbols(f: hd.Finger) -> FingerSymbols:
    j = SUB[f.name]
    n = f.dof
    dist = {"D_i": "D_{i}", "d": "d", "W_m": "W_{m}", "W_t": "W_{t}", "h": "h"}[f.face.distance]
    D = sp.Symbol(dist, positive=True)
    return FingerSymbols(
        j=j, n=n,
        qd=sp.MatrixSymbol(rf"\dot{{{bold('q')}}}_{{{j}}}", n, 1),
        J0=sp.MatrixSymbol(rf"J_{{0{j}}}", 3, n),
        JOmega=sp.MatrixSymbol(rf"J_{{\Omega {j}}}", 3, n),
        x0=sp.MatrixSymbol(rf"{bold('x')}_{{0{j}}}", 3, 1),
        H=sp.MatrixSymbol(rf"H_{{{j}}}", n, n),
        C=sp.MatrixSymbol(rf"C_{{{j}}}", n, n),
        Gamma=sp.MatrixSymbol(rf"\Gamma_{{N {j}}}", 3, 3),
        N_hat=sp.MatrixSymbol(rf"\hat{{{bold('N')}}}_{{{j}}}", 3, 1),
        r=sp.Symbol(f"r_{{{j}}}", positive=True),
        k=sp.Symbol(f"k_{{{j}}}", positive=True),
        dr=sp.Symbol(rf"\Delta r_{{{j}}}", positive=True),
        dr_dot=sp.Symbol(rf"\Delta \dot{{r}}_{{{j}}}", real=True),
        rho=sp.Symbol(rf"\left(r_{{{j}}} - \Delta r_{{{j}}}\right)", positive=True),
        xi=sp.Symbol(rf"\xi_{{{j}}}", positive=True),
        eta=sp.Symbol(rf"\eta_{{{j}}}", positive=True),
        T=sp.Symbol(f"T_{{{j}}}", nonnegative=True),
        face_distance=D / 2 if f.face.half else D,
        coords={a: sp.Symbol(f"{a}_{{{j}}}", real=True) for a in f.face.tangents},
    )


# Object and world symbols shared by all fingers.
R_AXIS = {a: sp.MatrixSymbol(rf"{bold('r')}_{{{a}}}", 3, 1) for a in AXES}
X = sp.MatrixSymbol(bold("x"), 3, 1)
XD = sp.MatrixSymbol(rf"\dot{{{bold('x')}}}", 3, 1)
X_M = sp.MatrixSymbol(rf"{bold('x')}_{{M}}", 3, 1)
OMEGA = sp.Matrix(sp.symbols(r"\omega_{x} \omega_{y} \omega_{z}", real=True))
OMEGA_VEC = sp.MatrixSymbol(bold(r"\omega"), 3, 1)
R_MAT = sp.MatrixSymbol(bold("R"), 3, 3)
I_OBJ = sp.MatrixSymbol(bold("I"), 3, 3)
M_OBJ, F_D = sp.symbols("m f_{d}", positive=True)
XI_C, ETA_C = sp.symbols(r"\xi \eta", positive=True)
SIGMA_R = sp.Symbol(r"\Sigma r", positive=True)


def unit(axis: str) -> sp.Matrix:
    e = sp.zeros(3, 1)
    e[AXES.index(axis)] = 1
    return e


@dataclass(frozen=True)
class RollingRow:
    """One Pfaffian row: coefficients of q̇_j (1×n), ẋ (1×3) and ω (1×3)."""

    label: str                   # the paper's name, e.g. "Y_i"
    q: sp.MatrixExpr
    x: sp.MatrixExpr
    w: sp.Matrix


def rolling_rows(f: hd.Finger, s: FingerSymbols) -> list[RollingRow]:
    """The two rows of (15)–(18) for finger f, derived from (11) and (8)–(10).

    With p = Rᵀ(x − x_0j) (object frame): p_a = −c_a along each tangent a (11), and along the
    normal p_n = sign·(Δr_j − r_j − D) = −sign·(ρ_j + D) (6). Along the motion
        d/dt c_a = −(ω × e_a)·p − r_aᵀ (ẋ − J_0j q̇_j),
    and the fingertip's contact point rolls with
        r_aᵀ (sign (−ṙ_n + Ω_j × r_n)) = sign (−(ω × e_n)·e_a + (e_n × e_a)·e_b r_bᵀ J_Ωj q̇_j).
    Each row is d/dt c_a minus ρ_j times that rolling velocity.
    """
    face = f.face
    sign = face.sign
    p = sp.zeros(3, 1)
    for a in face.tangents:
        p[AXES.index(a)] = -s.coords[a]
    p[AXES.index(face.normal)] = -sign * (s.rho + s.face_distance)
    e_n = unit(face.normal)
    rows = []
    for a in face.tangents:
        e_a = unit(a)
        b = next(c for c in AXES if c not in (a, face.normal))
        eps = e_n.cross(e_a).dot(unit(b))
        world = (-R_AXIS[a].T * XD + R_AXIS[a].T * s.J0 * s.qd
                 - s.rho * sign * eps * R_AXIS[b].T * s.JOmega * s.qd)
        obj = -OMEGA.cross(e_a).dot(p) - s.rho * sign * (-OMEGA.cross(e_n).dot(e_a))
        w_coeff = sp.Matrix([[sp.expand(obj).coeff(wk) for wk in OMEGA]])
        rows.append(RollingRow(label=f"{a}_{s.j}", q=world.diff(s.qd).T, x=world.diff(XD).T,
                               w=w_coeff))
    return rows


def normal_force(s: FingerSymbols) -> tuple[sp.Expr, sp.Expr]:
    """(21): f_j = k_j Δr_j² + ξ_j Δṙ_j and ξ_j = ξ π (2 r_j Δr_j − Δr_j²)."""
    return s.k * s.dr**2 + s.xi * s.dr_dot, XI_C * sp.pi * (2 * s.r * s.dr - s.dr**2)


def twist_dissipation(f: hd.Finger, s: FingerSymbols) -> tuple[sp.Expr, sp.Expr]:
    """(22): T_j = η_j (n_jᵀ (R ω − Ω_j))², n_j the face's normal axis; η_j = η · patch area."""
    n = R_AXIS[f.face.normal]
    rate = n.T * (R_MAT * OMEGA_VEC - s.JOmega * s.qd)
    return s.eta * sp.MatPow(rate, 2), ETA_C * sp.pi * (2 * s.r * s.dr - s.dr**2)


def kinetic_energy(fs: list[FingerSymbols]) -> sp.Expr:
    """(23)."""
    K = sum((s.qd.T * s.H * s.qd / 2 for s in fs), sp.ZeroMatrix(1, 1))
    return K + M_OBJ * XD.T * XD / 2 + OMEGA_VEC.T * I_OBJ * OMEGA_VEC / 2


def potential(fs: list[FingerSymbols]) -> sp.Expr:
    """(24): P = Σ_j ∫_0^Δr_j k_j ζ² dζ."""
    zeta = sp.Symbol(r"\zeta", positive=True)
    return sum(sp.integrate(s.k * zeta**2, (zeta, 0, s.dr)) for s in fs)


def control(s: FingerSymbols) -> tuple[sp.MatrixExpr, sp.MatrixExpr]:
    """(34) = (1) + (32), and the adaptive law (33)."""
    gain = s.r * F_D / (3 * SIGMA_R)
    u = (-F_D / SIGMA_R * s.J0.T * (s.x0 - X_M) - s.C * s.qd
         - gain * s.JOmega.T * s.N_hat)
    return u, gain * s.Gamma.inverse() * s.JOmega * s.qd


def energy(fs: list[FingerSymbols]
           ) -> tuple[sp.MatrixExpr, sp.MatrixExpr, list[tuple[sp.MatrixExpr, sp.Expr]]]:
    """φ, V_N and the dissipation terms (q̇_jᵀ C_j q̇_j, ξ_j Δṙ_j² + 2 T_j) of each finger:
    E = K + P + φ + V_N, dE/dt = −Σ_j (both) along solutions with A v = 0 (docs/model.md §7)."""
    phi = F_D / (2 * SIGMA_R) * sum((((s.x0 - X_M).T * (s.x0 - X_M)) for s in fs),
                                    sp.ZeroMatrix(1, 1))
    V_N = sum((s.N_hat.T * s.Gamma * s.N_hat / 2 for s in fs), sp.ZeroMatrix(1, 1))
    dissipated = [(s.qd.T * s.C * s.qd, s.xi * s.dr_dot**2 + 2 * s.T) for s in fs]
    return phi, V_N, dissipated


def tex(e) -> str:
    # SymPy prints a matrix term with a negative fractional coefficient as "+ - …"
    return sp.latex(e, mat_delim="(", mat_str="matrix").replace("+ -", "-")


def block(eq_no: str, title: str, lines: list[str], note: str | None) -> str:
    """One equation block: a fenced `math` block, so that markdown never reads the LaTeX line
    breaks (a `$$` block's `\\\\` is an escaped backslash to markdown, which runs the lines
    together)."""
    out = [f"### {eq_no} {title}", "", "```math", r"\begin{aligned}"]
    out += [rf"{line} \\" for line in lines[:-1]] + [lines[-1], r"\end{aligned}", "```", ""]
    if note:
        out += [f"*Differs from the paper:* {note}", ""]
    return "\n".join(out)


ROW_NOTES = {
    "index": "the paper's Z_qi has Δy_i for Δr_i.",
    "middle": "the paper labels the middle finger's ω coefficients X_ωi and Z_ωi.",
    "thumb": ("the paper omits X_qt and prints the X row's other two parts as Z_xt = −r_Zᵀ "
              "and Z_ωt (labels X_xt, X_ωt, and X_xt = −r_Xᵀ); for the Z row it gives "
              "Z_xt = −r_Yᵀ where the derivation gives −r_Zᵀ."),
}


def document(hand: hd.Hand | None = None) -> str:
    hand = hand or hd.shipped("three_finger")
    fs = [finger_symbols(f) for f in hand.fingers]
    parts = [
        "# The equations, as SymPy prints them",
        "",
        "Generated by `make equations` from derive/printing.py; do not edit. The symbols are",
        "the paper's, kept abstract (J_0j, J_Ωj, r_X, q̇_j are matrix symbols); (r_j − Δr_j) is",
        "one symbol, the fingertip's rolling radius. Each block names the paper's equation",
        "and says where the model differs from it. Conventions and the reasons for every",
        "difference: [model.md](model.md) (§4 rows, §3 contact, §5 energies, §6 control, §7",
        "certificate, §14 all corrections). ω is the object's angular velocity in its own",
        "frame (the code's w).",
        "",
        "## Rolling constraints (15)–(18)",
        "",
        "Derived from the contact coordinates (11) and the rolling velocity (8)–(10); each",
        "row reads `A_q q̇_j + A_x ẋ + A_ω ω = 0`.",
        "",
    ]
    for f, s in zip(hand.fingers, fs):
        lines = []
        for row in rolling_rows(f, s):
            name = row.label.split("_")[0] + "_{"
            lines += [rf"{name}q{s.j}}} &= {tex(row.q)}",
                      rf"{name}x{s.j}}} &= {tex(row.x)}",
                      rf"{name}\omega {s.j}}} &= {tex(row.w)}"]
        parts.append(block("(15)–(18)", f"{f.name}", lines, ROW_NOTES[f.name]))
    s = fs[0]
    f_expr, xi_expr = normal_force(s)
    parts += ["## Contact, energies (21)–(24)", "",
              block("(21)", "normal force (each finger j; shown for the index)",
                    [rf"f_{{{s.j}}} &= {tex(f_expr)}", rf"\xi_{{{s.j}}} &= {tex(xi_expr)}"],
                    None)]
    lines = [rf"T_{{{sj.j}}} &= {tex(twist_dissipation(f, sj)[0])}"
             for f, sj in zip(hand.fingers, fs)]
    lines.append(rf"\eta_{{{s.j}}} &= {tex(twist_dissipation(hand.fingers[0], s)[1])}")
    parts.append(block("(22)", "twist dissipation (η_j shown for the index)", lines,
                       "none in (22) itself; its generalized force ∂T_j/∂v dissipates power "
                       "2 T_j, which (31) and (45) write as T_j."))
    parts.append(block("(23)", "kinetic energy", [rf"K &= {tex(kinetic_energy(fs))}"],
                       None))
    parts.append(block("(24)", "fingertip potential", [rf"P &= {tex(potential(fs))}"],
                       None))
    parts += ["## Controller (1), (32)–(34) and adaptive law (33)", ""]
    for sj in fs:
        u, N_dot = control(sj)
        parts.append(block("(34), (33)", f"finger {sj.j}",
                           [rf"\boldsymbol{{u}}_{{{sj.j}}} &= {tex(u)}",
                            rf"\frac{{d}}{{dt}} {tex(sj.N_hat)} &= {tex(N_dot)}"],
                           None if sj.j != "i" else
                           "none; the paper writes J_ωj for J_Ωj in (32)–(33)."))
    phi, V_N, dissipated = energy(fs)
    dE = " + ".join(f"{tex(quad)} + {tex(scalar)}" for quad, scalar in dissipated)
    parts += ["## The energy and its dissipation (45)", "",
              block("(45)", "energy and its rate along solutions",
                    [r"E &= K + P + \varphi + V_N",
                     rf"\varphi &= {tex(phi)}", rf"V_N &= {tex(V_N)}",
                     rf"\frac{{dE}}{{dt}} &= -\left({dE}\right)"],
                    "the paper's E = K + ΔP + V (46)–(48) groups the same energy otherwise, "
                    "and its (45) has T_j where the dissipated power is 2 T_j. With gravity "
                    "on, E also holds gravity's potential.")]
    return "\n".join(parts).rstrip() + "\n"


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0]) if argv else OUT
    out.write_text(document(), encoding="utf-8")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
