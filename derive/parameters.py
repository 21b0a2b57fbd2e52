"""Run-time parameters as SymPy symbols, with names, units and Table I defaults.

Every number of Table I is an input of the generated functions, in the order listed
here; the manifest records the layout so the runtime packs values by name.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from . import hand as hd


@dataclass
class Param:
    """One named parameter block: a scalar, vector or matrix of symbols."""

    name: str
    shape: tuple[int, ...]
    unit: str
    doc: str
    default: list
    symbols: list[sp.Symbol] = field(default_factory=list)

    @property
    def size(self) -> int:
        n = 1
        for s in self.shape:
            n *= s
        return n

    def matrix(self) -> sp.Matrix:
        if len(self.shape) == 2:
            return sp.Matrix(self.shape[0], self.shape[1], self.symbols)
        return sp.Matrix(self.symbols)

    @property
    def scalar(self) -> sp.Symbol:
        assert self.shape == ()
        return self.symbols[0]


def _flatten(value) -> list[float]:
    if isinstance(value, (list, tuple)):
        out: list[float] = []
        for v in value:
            out.extend(_flatten(v))
        return out
    return [float(value)]


class Parameters:
    """The ordered parameter blocks of one hand."""

    def __init__(self) -> None:
        self.blocks: list[Param] = []
        self.by_name: dict[str, Param] = {}

    def add(self, name: str, shape: tuple[int, ...], unit: str, doc: str, default) -> Param:
        p = Param(name, shape, unit, doc, default)
        n = p.size
        safe = name.replace(".", "_")
        p.symbols = [sp.Symbol(f"{safe}_{k}" if n > 1 else safe, real=True) for k in range(n)]
        assert len(_flatten(default)) == n, name
        self.blocks.append(p)
        self.by_name[name] = p
        return p

    def __getitem__(self, name: str) -> Param:
        return self.by_name[name]

    @property
    def symbols(self) -> list[sp.Symbol]:
        return [s for b in self.blocks for s in b.symbols]

    def layout(self) -> list[dict]:
        out, offset = [], 0
        for b in self.blocks:
            out.append({"name": b.name, "shape": list(b.shape), "offset": offset, "size": b.size,
                        "unit": b.unit, "doc": b.doc, "default": b.default})
            offset += b.size
        return out


def hand_parameters(hand: hd.Hand) -> Parameters:
    """Declare every run-time parameter of `hand` (Table I values as defaults)."""
    P = Parameters()
    for f in hand.fingers:
        n = f.dof
        P.add(f"{f.name}.root", (3,), "m", "root of the finger's first joint, world frame", list(f.root))
        P.add(f"{f.name}.l", (3,), "m", "link lengths l_j1..l_j3", list(hd.LINK_LENGTHS))
        P.add(f"{f.name}.lg", (3,), "m", "mass-centre distances lg_j1..lg_j3 from the proximal joint",
              list(hd.LINK_MASS_CENTRES))
        P.add(f"{f.name}.m", (3,), "kg", "link masses m_j1..m_j3", list(hd.LINK_MASSES))
        for k in range(3):
            P.add(f"{f.name}.I{k + 1}", (3, 3), "kg m^2",
                  f"centroidal inertia of link {k + 1} in the link's frame",
                  hd.link_inertia_default(f, k))
        P.add(f"{f.name}.r", (), "m", "fingertip radius r_j", hd.TIP_RADIUS)
        P.add(f"{f.name}.k", (), "N/m^2", "fingertip stiffness k in f = k dr^2 (21)", hd.STIFFNESS)
        P.add(f"{f.name}.xi", (), "N s/m^2", "xi_j = xi * pi * (2 r dr - dr^2) (21)", hd.XI_COEFF)
        P.add(f"{f.name}.eta", (), "N m s", "eta_j = eta * pi * (2 r dr - dr^2) (22)", hd.ETA_COEFF)
        C = hd.JOINT_DAMPING[n]
        P.add(f"{f.name}.C", (n, n), "N m s/rad", "joint damping gain C_j of (1)",
              [[C[i] if i == j else 0.0 for j in range(n)] for i in range(n)])
        if hand.controller == "triple":
            P.add(f"{f.name}.Gamma_N", (3, 3), "N m rad", "adaptive gain Gamma_Nj of (33)",
                  [[hd.GAMMA_N if i == j else 0.0 for j in range(3)] for i in range(3)])
    o = hd.OBJECT
    P.add("object.D_i", (), "m", "centre to the +X (index) face", o["D_i"])
    P.add("object.d", (), "m", "centre to the -X face", o["d"])
    P.add("object.W_m", (), "m", "centre to the +Y (middle) face", o["W_m"])
    P.add("object.W_t", (), "m", "centre to the -Y (thumb) face", o["W_t"])
    P.add("object.h", (), "m", "height along r_Z (centre at mid-height)", o["h"])
    P.add("object.m", (), "kg", "object mass", o["m"])
    P.add("object.I", (3, 3), "kg m^2", "object inertia in the object frame",
          [[o["I"][i] if i == j else 0.0 for j in range(3)] for i in range(3)])
    P.add("control.f_d", (), "N", "nominal desired grasping force f_d", hd.F_D)
    P.add("model.alpha", (), "1/s", "constraint drift damping alpha (docs/model.md §5)", hd.ALPHA)
    P.add("model.gravity", (3,), "m/s^2", "gravity acceleration vector (paper: zero)", [0.0, 0.0, 0.0])
    return P
