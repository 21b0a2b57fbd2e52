"""Run-time parameters as SymPy symbols, with names, units, constraints and defaults.

Every parameter block is declared once here (finger_blocks, OBJECT_BLOCKS); the defaults come
from the hand file. Every number is an input of the generated functions, in the order listed
here; the manifest records the layout so the runtime packs and checks values by name.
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
    constraint: str = "finite"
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

    def add(self, name: str, shape: tuple[int, ...], unit: str, doc: str, default,
            constraint: str = "finite") -> Param:
        p = Param(name, shape, unit, doc, default, constraint)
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
                        "unit": b.unit, "doc": b.doc, "constraint": b.constraint,
                        "default": b.default})
            offset += b.size
        return out


@dataclass(frozen=True)
class Block:
    """A parameter block's declaration: its key within a finger or section, shape, unit,
    description and the constraint the runtime checks (see CONSTRAINTS)."""

    key: str
    shape: tuple[int, ...]
    unit: str
    doc: str
    constraint: str


# What each constraint kind means (written into the manifest; tripfinger/config/params.py checks it).
CONSTRAINTS = {
    "finite": "finite numbers",
    "positive": "every entry > 0",
    "nonnegative": "every entry >= 0 (zero switches it off)",
    "mass_centre": "every entry > 0 and <= the finger's link length l",
    "spd": "symmetric positive definite",
    "psd": "symmetric positive semi-definite",
    "inertia": "symmetric positive definite, principal moments obeying the triangle inequality",
    "unit": "a unit vector (|n| = 1 to 1e-9)",
    "tangent": "a unit vector orthogonal to the finger's face_normal (and face_u) to 1e-9",
    "superellipsoid_exponent": "every entry in [0.1, 1]: the surface convex and twice "
                               "differentiable (docs/model.md §16)",
}


def face_blocks(max_edges: int) -> list[Block]:
    """A polyhedral face's run-time geometry (hand.PolyFace), in the object frame whose origin
    is the centre of mass; tripfinger/config/polyhedron.py fills them from the object's faces."""
    return [
        Block("face_normal", (3,), "1", "outward unit normal n of the finger's face, object frame",
              "unit"),
        Block("face_u", (3,), "1", "tangent t_u of the face (n, t_u, t_v orthonormal)", "tangent"),
        Block("face_v", (3,), "1", "tangent t_v of the face (n, t_u, t_v orthonormal)", "tangent"),
        Block("face_offset", (), "m", "offset c of the face's plane n·p = c from the centre of "
              "mass", "finite"),
        Block("face_a", (max_edges,), "1", "edge half-planes a_k u + b_k v <= c_k: a_k", "finite"),
        Block("face_b", (max_edges,), "1", "edge half-planes a_k u + b_k v <= c_k: b_k", "finite"),
        Block("face_c", (max_edges,), "m", "edge half-planes a_k u + b_k v <= c_k: c_k (an unused "
              "row is 0, 0, 1)", "finite"),
    ]


def link_blocks(n_links: int) -> list[Block]:
    """A format-1 finger's root and links as run-time parameters (a format-2 finger's are
    exact constants of its chain, derive/chain.py)."""
    return [
        Block("root", (3,), "m", "root of the finger's first joint, world frame", "finite"),
        Block("l", (n_links,), "m", "link lengths l_j1..l_j3", "positive"),
        Block("lg", (n_links,), "m", "mass-centre distances lg_j1..lg_j3 from the proximal joint",
              "mass_centre"),
        Block("m", (n_links,), "kg", "link masses m_j1..m_j3", "positive"),
        *[Block(f"I{k + 1}", (3, 3), "kg m^2",
                f"centroidal inertia of link {k + 1} in the link's frame", "inertia")
          for k in range(n_links)],
    ]


def finger_blocks(n_joints: int, n_links: int, adaptive: bool,
                  max_edges: int | None = None, links: bool = True) -> list[Block]:
    """Every per-finger parameter block, declared once (units from docs/model.md §3);
    `links`: the format-1 link blocks first."""
    blocks = [
        *(link_blocks(n_links) if links else []),
        Block("r", (), "m", "fingertip radius r_j", "positive"),
        Block("k", (), "N/m^2", "fingertip stiffness k in f = k dr^2 (21)", "positive"),
        Block("xi", (), "N s/m^3", "xi_j = xi * pi * (2 r dr - dr^2) (21)", "nonnegative"),
        Block("eta", (), "N s/m", "eta_j = eta * pi * (2 r dr - dr^2) (22)", "nonnegative"),
        Block("C", (n_joints, n_joints), "N m s/rad", "joint damping gain C_j of (1)", "psd"),
    ]
    if adaptive:
        blocks.append(Block("Gamma_N", (3, 3), "N/m", "adaptive gain Gamma_Nj of (33)", "spd"))
    if max_edges is not None:
        blocks += face_blocks(max_edges)
    return blocks


# The box's size (its four side faces at these distances); absent from a polyhedral model.
BOX_BLOCKS = [
    Block("object.D_i", (), "m", "centre to the +X (index) face", "positive"),
    Block("object.d", (), "m", "centre to the -X face", "positive"),
    Block("object.W_m", (), "m", "centre to the +Y (middle) face", "positive"),
    Block("object.W_t", (), "m", "centre to the -Y (thumb) face", "positive"),
    Block("object.h", (), "m", "height along r_Z (centre at mid-height)", "positive"),
]
# The superellipsoid's shape (derive/surface.py); only on a surface model.
SURFACE_BLOCKS = [
    Block("object.semi_axes", (3,), "m", "semi-axes a, b, c along the object's X, Y, Z",
          "positive"),
    Block("object.exponents", (2,), "1", "superellipsoid exponents (e1 north-south, e2 east-"
          "west); (1, 1) is the ellipsoid, towards 0 the box", "superellipsoid_exponent"),
]
OBJECT_BLOCKS = [
    Block("object.m", (), "kg", "object mass", "positive"),
    Block("object.I", (3, 3), "kg m^2", "object inertia in the object frame", "inertia"),
    Block("control.f_d", (), "N", "nominal desired grasping force f_d", "nonnegative"),
    Block("model.alpha", (), "1/s", "constraint drift damping alpha (docs/model.md §5)",
          "nonnegative"),
    Block("model.gravity", (3,), "m/s^2", "gravity acceleration vector (paper: zero)", "finite"),
]


def _default(where: str, shape: tuple[int, ...], value):
    """A hand file's default for a block of `shape`; an n x n matrix may be its diagonal."""
    if value is None:
        raise hd.HandError(f"{where}: no default value in the hand file")
    if len(shape) == 2 and isinstance(value, list) and value and all(
            not isinstance(v, list) for v in value):
        value = [[float(value[i]) if i == j else 0.0 for j in range(shape[1])]
                 for i in range(shape[0])]
    n = 1
    for s in shape:
        n *= s
    if len(_flatten(value)) != n:
        raise hd.HandError(f"{where} = {value!r}: expected shape {list(shape)}")
    return value


def hand_parameters(hand: hd.Hand) -> Parameters:
    """Declare every run-time parameter of `hand`, with the hand file's defaults."""
    P = Parameters()
    for f in hand.fingers:
        values = {**f.defaults, "root": list(f.root)}
        max_edges = f.face.max_edges if isinstance(f.face, hd.PolyFace) else None
        for b in finger_blocks(f.dof, f.n_links, hand.adaptive, max_edges, f.chain is None):
            name = f"{f.name}.{b.key}"
            P.add(name, b.shape, b.unit, b.doc, _default(name, b.shape, values.get(b.key)),
                  b.constraint)
    shape = SURFACE_BLOCKS if hand.curved else [] if hand.polyhedral else BOX_BLOCKS
    for b in shape + OBJECT_BLOCKS:
        sec, key = b.key.split(".")
        P.add(b.key, b.shape, b.unit, b.doc,
              _default(b.key, b.shape, hand.defaults.get(sec, {}).get(key)), b.constraint)
    return P
