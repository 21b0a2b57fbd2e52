"""Parameters and initial state as frozen, typed dataclasses (Table I by default).

Table I comes from the generated model's `table1.toml`; a user's TOML or `--set KEY=VALUE`
overrides any subset with dotted keys (`object.m`, `index.C`, `integrator.rtol`, `t_end`,
`fingers`). Values are checked on construction; every error names the key, the value and
what is allowed. Matrices may be given in full or, where diagonal, as their diagonal.
Units: SI throughout (m, kg, kg·m², s, rad, N).
"""
from __future__ import annotations

import ctypes
import difflib
import math
import os
import stat
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError
from .model import generated_dir

Vec = tuple[float, ...]
Mat = tuple[tuple[float, ...], ...]
FINGER_NAMES = ("index", "middle", "thumb")
DOF = {"index": 4, "middle": 4, "thumb": 5}


def _fmt(v: Any) -> str:
    s = repr(v)
    return s if len(s) <= 80 else s[:77] + "..."


def _number(key: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
        raise ConfigError(f"{key} = {_fmt(v)}: expected a number")
    x = float(v)
    if not math.isfinite(x):
        raise ConfigError(f"{key} = {_fmt(v)}: must be a finite number")
    return x


def _vector(key: str, v: Any, n: int) -> Vec:
    if not isinstance(v, (list, tuple, np.ndarray)):
        raise ConfigError(f"{key} = {_fmt(v)}: expected a list of {n} numbers")
    if len(v) != n:
        raise ConfigError(f"{key} = {_fmt(v)}: expected {n} numbers, got {len(v)}")
    return tuple(_number(f"{key}[{i}]", x) for i, x in enumerate(v))


def _matrix(key: str, v: Any, n: int) -> Mat:
    """An n×n matrix, given in full or as its diagonal."""
    if isinstance(v, (list, tuple, np.ndarray)) and len(v) == n and all(
            not isinstance(x, (list, tuple, np.ndarray)) for x in v):
        d = _vector(key, v, n)
        return tuple(tuple(d[i] if i == j else 0.0 for j in range(n)) for i in range(n))
    if not isinstance(v, (list, tuple, np.ndarray)) or len(v) != n:
        raise ConfigError(f"{key} = {_fmt(v)}: expected a {n}x{n} matrix or its {n} diagonal "
                          "entries")
    return tuple(_vector(f"{key}[{i}]", row, n) for i, row in enumerate(v))


def _positive(key: str, x: float) -> float:
    if not x > 0:
        raise ConfigError(f"{key} = {x!r}: must be > 0")
    return x


def _nonnegative(key: str, x: float) -> float:
    if not x >= 0:
        raise ConfigError(f"{key} = {x!r}: must be >= 0 (zero switches it off)")
    return x


def _symmetric(key: str, M: Mat) -> np.ndarray:
    A = np.array(M)
    if not np.allclose(A, A.T, rtol=1e-12, atol=1e-15 * max(1.0, np.abs(A).max())):
        raise ConfigError(f"{key} = {_fmt(M)}: must be symmetric")
    return A


def _spd(key: str, M: Mat, semi: bool = False) -> None:
    A = _symmetric(key, M)
    ev = np.linalg.eigvalsh(A)
    scale = max(np.abs(ev).max(), 1e-300)
    if semi and ev.min() < -1e-12 * scale:
        raise ConfigError(f"{key} = {_fmt(M)}: must be positive semi-definite (smallest "
                          f"eigenvalue {ev.min():.3g})")
    if not semi and not ev.min() > 0:
        raise ConfigError(f"{key} = {_fmt(M)}: must be positive definite (smallest "
                          f"eigenvalue {ev.min():.3g})")


def _inertia(key: str, M: Mat) -> None:
    _spd(key, M)
    a, b, c = np.sort(np.linalg.eigvalsh(np.array(M)))
    if a + b < c * (1 - 1e-9):
        raise ConfigError(f"{key} = {_fmt(M)}: principal moments {a:.3g}, {b:.3g}, {c:.3g} break "
                          "the triangle inequality (no rigid body has them)")


@dataclass(frozen=True)
class FingerParams:
    """One finger: Table I's links, fingertip and gains, and its initial state.

    root [m], l (link lengths) [m], lg (mass-centre distances) [m], m [kg],
    I1..I3 (centroidal, link frame) [kg m²], r [m], k [N/m²], xi [N s/m²], eta [N m s]
    (ξ_j = xi·π(2rΔr − Δr²), η_j = eta·π(2rΔr − Δr²)), C [N m s/rad], Gamma_N [N m rad],
    q0 [rad], qd0 [rad/s], N_hat0.
    """

    name: str
    root: Vec
    l: Vec
    lg: Vec
    m: Vec
    I1: Mat
    I2: Mat
    I3: Mat
    r: float
    k: float
    xi: float
    eta: float
    C: Mat
    Gamma_N: Mat
    q0: Vec
    qd0: Vec
    N_hat0: Vec

    def __post_init__(self) -> None:
        n, p = DOF[self.name], self.name
        for fname in ("l", "lg", "m"):
            for i, x in enumerate(getattr(self, fname)):
                _positive(f"{p}.{fname}[{i}]", x)
        for i, (lg, l) in enumerate(zip(self.lg, self.l)):
            if lg > l:
                raise ConfigError(f"{p}.lg[{i}] = {lg!r}: the mass centre must lie on the link "
                                  f"(<= l[{i}] = {l!r})")
        for k in ("I1", "I2", "I3"):
            _inertia(f"{p}.{k}", getattr(self, k))
        _positive(f"{p}.r", self.r)
        _positive(f"{p}.k", self.k)
        _nonnegative(f"{p}.xi", self.xi)
        _nonnegative(f"{p}.eta", self.eta)
        if len(self.C) != n:
            raise ConfigError(f"{p}.C: expected {n}x{n} for the {n}-joint {p}")
        _spd(f"{p}.C", self.C, semi=True)
        _spd(f"{p}.Gamma_N", self.Gamma_N)
        if len(self.q0) != n or len(self.qd0) != n:
            raise ConfigError(f"{p}.q0/qd0: expected {n} values for the {n}-joint {p}")


@dataclass(frozen=True)
class ObjectParams:
    """The box: D_i, d, W_m, W_t (centre-to-face distances) [m], h [m], m [kg], I [kg m²],
    and its initial pose and velocity: x0 [m], R0 (object→world), xd0 [m/s], w0 [rad/s, object
    frame]."""

    D_i: float
    d: float
    W_m: float
    W_t: float
    h: float
    m: float
    I: Mat
    x0: Vec
    R0: Mat
    xd0: Vec
    w0: Vec

    def __post_init__(self) -> None:
        for k in ("D_i", "d", "W_m", "W_t", "h", "m"):
            _positive(f"object.{k}", getattr(self, k))
        _inertia("object.I", self.I)
        R = np.array(self.R0)
        if not (np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0):
            raise ConfigError(f"object.R0 = {_fmt(self.R0)}: must be a rotation matrix "
                              "(orthonormal, det +1)")


METHODS = ("dop853", "dopri5")
# Default step budget: Table I needs ~1,600 DOP853 steps per simulated second; a run that
# needs 100× that is stopped as integrator_failed rather than left running for hours.
STEPS_PER_SECOND = 200_000
MAX_C_LONG = 2 ** (8 * ctypes.sizeof(ctypes.c_long) - 1) - 1   # max_steps is a C long
MAX_CONFIG_BYTES = 1 << 20   # a config or sweep file is a few kB; refuse anything over 1 MiB


@dataclass(frozen=True)
class IntegratorOptions:
    """rtol, atol (in (0, 1)), dt_out [s] between output samples, max_steps, h_max [s], and
    method: "dop853" (Dormand–Prince 8(5,3), the default: fewest evaluations, measured in
    `make bench`) or "dopri5" (Dormand–Prince 5(4))."""

    rtol: float = 1e-8
    atol: float = 1e-10
    dt_out: float = 1e-3
    max_steps: int | None = None   # None: STEPS_PER_SECOND per simulated second
    h_max: float = 1e-2
    method: str = "dop853"

    def __post_init__(self) -> None:
        for k in ("rtol", "atol"):
            x = getattr(self, k)
            if not 0 < x < 1:
                raise ConfigError(f"integrator.{k} = {x!r}: must lie in (0, 1)")
        _positive("integrator.dt_out", self.dt_out)
        _positive("integrator.h_max", self.h_max)
        if self.max_steps is not None and not 1 <= self.max_steps <= MAX_C_LONG:
            raise ConfigError(f"integrator.max_steps = {self.max_steps!r}: must be an integer "
                              f"in [1, {MAX_C_LONG}] (a C long)")
        if self.method not in METHODS:
            raise ConfigError(f"integrator.method = {self.method!r}: must be one of "
                              f"{', '.join(METHODS)}")


# --- initial grasp by inverse kinematics (issue 7, DESIGN.md §9; see tripfinger/ik.py) --------
@dataclass(frozen=True)
class GraspFinger:
    """One finger's requested contact: coords on its face [m] (index: Y, Z; middle and thumb:
    X, Z), penetration delta_r [m], the reference posture q_ref [rad] the IK stayed closest to,
    and the fingertip-centre residual [m] of the solved joint angles."""

    name: str
    coords: Vec
    delta_r: float
    q_ref: Vec
    residual: float


@dataclass(frozen=True)
class GraspParams:
    """An initial grasp: object pose x [m], R (object→world) and one GraspFinger per finger."""

    x: Vec
    R: Mat
    fingers: tuple[GraspFinger, ...]

    def to_dict(self) -> dict:
        """The [grasp] section that reproduces this grasp."""
        out: dict[str, Any] = {"x": list(self.x), "R": _plain(self.R)}
        for f in self.fingers:
            out[f.name] = list(f.coords)
        by = {f.name: f.delta_r for f in self.fingers}
        out["delta_r"] = [by[n] for n in FINGER_NAMES if n in by]
        return out
# --- end initial grasp -------------------------------------------------------------------------


@dataclass(frozen=True)
class Params:
    """A whole run: the hand (2 or 3 fingers), object, controller, model and integrator.

    f_d [N] (>= 0; zero turns the controller's grasp off), alpha [1/s] (constraint drift
    damping), gravity [m/s²]. `notes` records what the configuration implied (e.g. an
    inertia from the uniform-box formula, ignored keys).
    """

    fingers: int
    hand: tuple[FingerParams, ...]
    object: ObjectParams
    f_d: float = 1.0
    alpha: float = 100.0
    gravity: Vec = (0.0, 0.0, 0.0)
    t_end: float = 5.0
    integrator: IntegratorOptions = field(default_factory=IntegratorOptions)
    notes: tuple[str, ...] = ()
    grasp: GraspParams | None = None  # initial grasp (issue 7): q0 then solved by IK

    def __post_init__(self) -> None:
        if self.fingers not in (2, 3):
            raise ConfigError(f"fingers = {self.fingers!r}: must be 2 or 3")
        _nonnegative("control.f_d", self.f_d)
        _nonnegative("model.alpha", self.alpha)
        _positive("t_end", self.t_end)

    @property
    def model_name(self) -> str:
        return "three_finger" if self.fingers == 3 else "two_finger"

    def finger(self, name: str) -> FingerParams:
        for f in self.hand:
            if f.name == name:
                return f
        raise KeyError(name)

    def to_dict(self) -> dict:
        """The configuration as nested plain data (TOML/JSON), enough to rebuild it."""
        out: dict[str, Any] = {"fingers": self.fingers, "t_end": self.t_end}
        for f in self.hand:
            d = {k.name: _plain(getattr(f, k.name)) for k in fields(f) if k.name != "name"}
            if self.fingers == 2:
                d.pop("Gamma_N")
                d.pop("N_hat0")
            out[f.name] = d
        out["object"] = {k.name: _plain(getattr(self.object, k.name)) for k in fields(self.object)}
        out["control"] = {"f_d": self.f_d}
        out["model"] = {"alpha": self.alpha, "gravity": list(self.gravity)}
        out["integrator"] = {k.name: getattr(self.integrator, k.name)
                             for k in fields(self.integrator)
                             if getattr(self.integrator, k.name) is not None}
        # --- initial grasp (issue 7): the request, with q0 as the IK's reference posture ---
        if self.grasp is not None:
            out["grasp"] = self.grasp.to_dict()
            for g in self.grasp.fingers:
                out[g.name]["q0"] = list(g.q_ref)
        return out

    def with_values(self, **overrides: Any) -> "Params":
        """A copy with dotted-key overrides, e.g. with_values(**{"object.m": 0.06})."""
        return from_dict(self.to_dict(), overrides)


def _plain(v):
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    return v


# ---------------------------------------------------------------------------------------------
# From configuration data

_FINGER_KEYS = [f.name for f in fields(FingerParams) if f.name != "name"]
_OBJECT_KEYS = [f.name for f in fields(ObjectParams)]
_INTEGRATOR_KEYS = [f.name for f in fields(IntegratorOptions)]
SECTIONS = {**{n: _FINGER_KEYS for n in FINGER_NAMES}, "object": _OBJECT_KEYS,
            "control": ["f_d"], "model": ["alpha", "gravity"], "integrator": _INTEGRATOR_KEYS}
TOP_LEVEL = ["fingers", "t_end"]
# --- initial grasp (issue 7): [grasp] keys, resolved by ik.resolve_grasp -----------------------
GRASP_KEYS = ["x", "R", "rotvec", "index", "middle", "thumb", "delta_r"]
SECTIONS["grasp"] = GRASP_KEYS
# --- end initial grasp -------------------------------------------------------------------------


def all_keys() -> list[str]:
    return TOP_LEVEL + [f"{s}.{k}" for s, ks in SECTIONS.items() for k in ks]


def _unknown(key: str) -> ConfigError:
    close = difflib.get_close_matches(key, all_keys(), n=1, cutoff=0.6)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    return ConfigError(f"unknown key {key!r}{hint}")


def table1_data() -> dict:
    """Table I (three fingers) as configuration data, from the generated model."""
    return tomllib.loads((generated_dir() / "three_finger" / "table1.toml").read_text())


def flatten(data: dict, prefix: str = "") -> dict[str, Any]:
    """{"object": {"m": 1}} → {"object.m": 1}; keys are checked against the known layout."""
    out: dict[str, Any] = {}
    for k, v in data.items():
        key = f"{prefix}{k}"
        if not prefix and k in SECTIONS:
            if not isinstance(v, dict):
                raise ConfigError(f"{k} = {_fmt(v)}: expected a table [{k}]")
            out.update(flatten(v, f"{k}."))
        elif not prefix and k in TOP_LEVEL:
            out[key] = v
        elif prefix and key in all_keys():
            out[key] = v
        else:
            raise _unknown(key)
    return out


def box_inertia(m: float, depth: float, width: float, h: float) -> Mat:
    """The uniform box's inertia diag(m/12·(w² + h²), m/12·(d² + h²), m/12·(d² + w²))."""
    return ((m / 12 * (width**2 + h**2), 0.0, 0.0), (0.0, m / 12 * (depth**2 + h**2), 0.0),
            (0.0, 0.0, m / 12 * (depth**2 + width**2)))


def from_dict(data: dict | None = None, overrides: dict[str, Any] | None = None) -> Params:
    """Params from Table I, updated by nested `data` (a TOML table) and dotted `overrides`."""
    base = flatten(table1_data())
    user = flatten(data or {})
    for k, v in (overrides or {}).items():
        if k not in all_keys():
            raise _unknown(k)
        user[k] = v
    values = {**base, **user}
    notes: list[str] = []
    fingers = values.get("fingers", 3)
    if isinstance(fingers, bool) or fingers not in (2, 3):
        raise ConfigError(f"fingers = {_fmt(fingers)}: must be 2 or 3")
    names = FINGER_NAMES if fingers == 3 else ("middle", "thumb")
    if fingers == 2:
        ignored = sorted(k for k in user if k.startswith("index.")
                         or k.endswith(".Gamma_N") or k.endswith(".N_hat0"))
        if ignored:
            notes.append("two fingers: ignored " + ", ".join(ignored))
    obj_geometry = {"object.D_i", "object.d", "object.W_m", "object.W_t", "object.h", "object.m"}
    if obj_geometry & set(user) and "object.I" not in user:
        values["object.I"] = box_inertia(
            _number("object.m", values["object.m"]),
            _number("object.D_i", values["object.D_i"]) + _number("object.d", values["object.d"]),
            _number("object.W_m", values["object.W_m"]) + _number("object.W_t", values["object.W_t"]),
            _number("object.h", values["object.h"]))
        notes.append("object.I from the uniform-box formula (size or mass changed, no inertia "
                     "given)")

    def finger(name: str) -> FingerParams:
        n = DOF[name]
        g = lambda k: values[f"{name}.{k}"]  # noqa: E731
        return FingerParams(
            name=name, root=_vector(f"{name}.root", g("root"), 3), l=_vector(f"{name}.l", g("l"), 3),
            lg=_vector(f"{name}.lg", g("lg"), 3), m=_vector(f"{name}.m", g("m"), 3),
            I1=_matrix(f"{name}.I1", g("I1"), 3), I2=_matrix(f"{name}.I2", g("I2"), 3),
            I3=_matrix(f"{name}.I3", g("I3"), 3), r=_number(f"{name}.r", g("r")),
            k=_number(f"{name}.k", g("k")), xi=_number(f"{name}.xi", g("xi")),
            eta=_number(f"{name}.eta", g("eta")), C=_matrix(f"{name}.C", g("C"), n),
            Gamma_N=_matrix(f"{name}.Gamma_N", g("Gamma_N"), 3),
            q0=_vector(f"{name}.q0", g("q0"), n), qd0=_vector(f"{name}.qd0", g("qd0"), n),
            N_hat0=_vector(f"{name}.N_hat0", g("N_hat0"), 3))

    o = lambda k: values[f"object.{k}"]  # noqa: E731
    obj = ObjectParams(
        D_i=_number("object.D_i", o("D_i")), d=_number("object.d", o("d")),
        W_m=_number("object.W_m", o("W_m")), W_t=_number("object.W_t", o("W_t")),
        h=_number("object.h", o("h")), m=_number("object.m", o("m")),
        I=_matrix("object.I", o("I"), 3), x0=_vector("object.x0", o("x0"), 3),
        R0=_matrix("object.R0", o("R0"), 3), xd0=_vector("object.xd0", o("xd0"), 3),
        w0=_vector("object.w0", o("w0"), 3))
    integ = {}
    for k in _INTEGRATOR_KEYS:
        key = f"integrator.{k}"
        if key in values:
            if k == "max_steps":
                v = values[key]
                if isinstance(v, bool) or not isinstance(v, int):
                    raise ConfigError(f"{key} = {_fmt(v)}: expected an integer")
                integ[k] = v
            elif k == "method":
                integ[k] = values[key]
            else:
                integ[k] = _number(key, values[key])
    params = Params(
        fingers=fingers, hand=tuple(finger(n) for n in names), object=obj,
        f_d=_number("control.f_d", values["control.f_d"]),
        alpha=_number("model.alpha", values["model.alpha"]),
        gravity=_vector("model.gravity", values["model.gravity"], 3),
        t_end=_number("t_end", values.get("t_end", 5.0)),
        integrator=IntegratorOptions(**integ), notes=tuple(notes))
    # --- initial grasp (issue 7): joint angles by inverse kinematics when grasp.* is given ---
    grasp_user = {k: v for k, v in user.items() if k.startswith("grasp.")}
    if grasp_user:
        from .ik import resolve_grasp
        params = resolve_grasp(params, grasp_user)
    return params


def load_toml(path: str | Path) -> dict:
    """Read a TOML file (a regular file of at most MAX_CONFIG_BYTES, UTF-8 with or without a
    BOM); errors name the file: syntax errors with line and column."""
    p = Path(path)
    where = f"config file {str(p)!r}"
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK)  # a FIFO must not block the open
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            os.close(fd)
            raise ConfigError(f"{where}: not a regular file (a pipe, device or folder); "
                              "give the file itself")
        with open(fd, "rb") as f:
            data = f.read(MAX_CONFIG_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"{where}: cannot be read ({exc.strerror or exc})") from None
    if len(data) > MAX_CONFIG_BYTES:
        raise ConfigError(f"{where}: larger than {MAX_CONFIG_BYTES >> 10} KiB; a configuration "
                          "is a few kB")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{where}: not UTF-8 text (byte {exc.start}: "
                          f"{data[exc.start:exc.start + 1]!r}); save it as UTF-8") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{where}: TOML syntax error: {exc}") from None


def table1() -> Params:
    """Table I (three fingers), the default run."""
    return from_dict()


def pack(params: Params, manifest: dict) -> np.ndarray:
    """The generated parameter vector, in the manifest's order."""
    vals: dict[str, Any] = {"control.f_d": params.f_d, "model.alpha": params.alpha,
                            "model.gravity": params.gravity}
    for f in params.hand:
        for k in ("root", "l", "lg", "m", "I1", "I2", "I3", "r", "k", "xi", "eta", "C", "Gamma_N"):
            vals[f"{f.name}.{k}"] = getattr(f, k)
    for k in ("D_i", "d", "W_m", "W_t", "h", "m", "I"):
        vals[f"object.{k}"] = getattr(params.object, k)
    layout = manifest["parameters"]["layout"]
    p = np.empty(manifest["parameters"]["size"])
    for b in layout:
        arr = np.asarray(vals[b["name"]], dtype=float).ravel()
        if arr.size != b["size"]:
            raise ConfigError(f"{b['name']}: expected {b['size']} values, got {arr.size}")
        p[b["offset"]:b["offset"] + b["size"]] = arr
    return p


__all__ = ["Params", "FingerParams", "ObjectParams", "IntegratorOptions", "GraspParams",
           "GraspFinger", "from_dict",
           "load_toml", "table1", "pack", "replace", "box_inertia"]
