"""Derivatives of the closed loop at run time, from the serialized right-hand side.

`make derive` ships each model's ẋ = f(x, p) as generated/<model>/rhs.casadi (CasADi's own
serialization). Here it is loaded with `casadi.Function.load` (no SymPy) and differentiated
on demand by CasADi's algorithmic differentiation:

  jac_x(x, p) = ∂f/∂x          (nx × nx), the state Jacobian
  jac_p(x, p) = ∂f/∂p          (nx × np), the parameter Jacobian
  jvp_p(x, p, dp) = ∂f/∂p · dp  (nx), one column of it along a parameter direction
  djac(x, p, dx, dp) = d/dε ∂f/∂x (x + ε dx, p + ε dp) at ε = 0   (nx × nx), second
                       derivatives as the directional derivative of the state Jacobian

Each is evaluated by CasADi's virtual machine, or (`compiled=True`) generated as C and
built into the per-user cache on first request, under build.compile_cached's rules (key =
hash of the C source, CasADi version, compiler and flags; checked record; lock; atomic
rename). Nothing here is compiled into the model's own library.
"""
from __future__ import annotations

import functools
import hashlib
import os
import sys
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from ..base.errors import CompileError
from ..compiled.build import compile_cached
from ..compiled.model import cache_dir, is_shipped, model_dir, read_manifest
from ..compiled.modelfiles import stamp, verify_files

SERIALIZED = "rhs.casadi"
KINDS = ("jac_x", "jac_p", "jvp_p", "djac")
# -O0: the Jacobian's C is large and straight-line; -O2 takes minutes for no gain here.
DERIV_CFLAGS = ("-O0", "-fPIC", "-shared", "-fno-fast-math")


def rhs_function(model_ref: str) -> ca.Function:
    """The serialized right-hand side f(x, p) of model `model_ref` (a shipped model's name or
    a model folder), checked against its manifest's hash."""
    folder = model_dir(model_ref)
    return _rhs_function(str(folder), () if is_shipped(folder) else stamp(folder))


@functools.lru_cache(maxsize=None)
def _rhs_function(folder: str, files: tuple = ()) -> ca.Function:
    verify_files(Path(folder), read_manifest(Path(folder)), (SERIALIZED,),
                 shipped=is_shipped(Path(folder)))
    try:
        return ca.Function.load(str(Path(folder) / SERIALIZED))
    except RuntimeError as exc:
        raise CompileError(f"{str(Path(folder) / SERIALIZED)!r}: CasADi cannot load it "
                           f"({' '.join(str(exc).split())[:200]})") from None


def _name(model_ref: str) -> str:
    """The model's name (an identifier, checked by read_manifest) for cache file names."""
    return read_manifest(model_dir(model_ref))["model"]


def symbolic(model_name: str, kind: str, cse: bool = False) -> ca.Function:
    """The derivative `kind` (one of KINDS) of the model's f as a CasADi SX function.

    cse (common subexpressions merged; for generated C) costs seconds to form and saves
    little in the virtual machine, so it is off there.
    """
    if kind not in KINDS:
        raise ValueError(f"unknown derivative {kind!r}; known: {', '.join(KINDS)}")
    f = rhs_function(model_name)
    x = ca.SX.sym("x", f.size1_in(0))
    p = ca.SX.sym("p", f.size1_in(1))
    dx = ca.SX.sym("dx", x.shape[0])
    dp = ca.SX.sym("dp", p.shape[0])
    xdot = f(x, p)
    opts = {"cse": cse}
    if kind == "jac_p":
        return ca.Function("jac_p", [x, p], [ca.jacobian(xdot, p)], ["x", "p"], ["jac_p"], opts)
    if kind == "jvp_p":
        return ca.Function("jvp_p", [x, p, dp], [ca.jtimes(xdot, p, dp)], ["x", "p", "dp"],
                           ["jvp_p"], opts)
    J = ca.jacobian(xdot, x)
    if kind == "jac_x":
        return ca.Function("jac_x", [x, p], [J], ["x", "p"], ["jac_x"], opts)
    dJ = ca.jtimes(ca.vec(J), ca.vertcat(x, p), ca.vertcat(dx, dp))
    return ca.Function("djac", [x, p, dx, dp], [ca.reshape(dJ, J.shape)],
                       ["x", "p", "dx", "dp"], ["djac"], opts)


def _source(model_name: str, kind: str) -> Path:
    """The generated C of one derivative in the cache (written once, atomically)."""
    f = rhs_function(model_name)
    key = hashlib.sha256(f.serialize().encode() + kind.encode() + ca.__version__.encode())
    src = cache_dir() / f"{_name(model_name)}_{kind}-{key.hexdigest()[:24]}.c"
    if not src.is_file():
        with tempfile.TemporaryDirectory(dir=cache_dir()) as tmp:
            gen = ca.CodeGenerator(f"{kind}.c", {"with_header": False})
            gen.add(symbolic(model_name, kind, cse=True))
            gen.generate(tmp + os.sep)
            os.replace(Path(tmp) / f"{kind}.c", src)
    return src


@functools.lru_cache(maxsize=None)
def _function(model_name: str, kind: str, compiled: bool) -> ca.Function:
    if not compiled:
        return symbolic(model_name, kind)
    src = _source(model_name, kind)
    name = f"{_name(model_name)}_{kind}"
    if not any(cache_dir().glob(f"{name}-*.so")):
        print(f"tripfinger: compiling {name} into {cache_dir()} (first use only)",
              file=sys.stderr)
    lib = compile_cached(name, [src], DERIV_CFLAGS, src.parent)
    try:
        return ca.external(kind, str(lib))
    except RuntimeError as exc:
        raise CompileError(f"loading {lib} failed: {exc}") from None


class Derivatives:
    """The closed loop's derivatives for one model, evaluated in CasADi or compiled."""

    def __init__(self, model_name: str = "three_finger", compiled: bool = False):
        self.model_name = model_name
        self.compiled = compiled

    def function(self, kind: str) -> ca.Function:
        return _function(self.model_name, kind, self.compiled)

    def rhs(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        return np.asarray(rhs_function(self.model_name)(x, p)).ravel()

    def jac_x(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """∂f/∂x at (x, p)."""
        return np.asarray(self.function("jac_x")(x, p))

    def jac_p(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """∂f/∂p at (x, p)."""
        return np.asarray(self.function("jac_p")(x, p))

    def jvp_p(self, x: np.ndarray, p: np.ndarray, dp: np.ndarray) -> np.ndarray:
        """∂f/∂p · dp at (x, p)."""
        return np.asarray(self.function("jvp_p")(x, p, dp)).ravel()

    def djac(self, x: np.ndarray, p: np.ndarray, dx: np.ndarray, dp: np.ndarray) -> np.ndarray:
        """The derivative of ∂f/∂x along (dx, dp): Σ_k ∂²f/∂x∂z_k · dz_k, z = (x, p)."""
        return np.asarray(self.function("djac")(x, p, dx, dp))


def derivatives(model_name: str = "three_finger", compiled: bool = False) -> Derivatives:
    """The Derivatives of model `model_name` (a shipped model's name or a model folder), one
    per model folder per process."""
    return _derivatives(str(model_dir(model_name)), compiled)


@functools.lru_cache(maxsize=None)
def _derivatives(folder: str, compiled: bool) -> Derivatives:
    return Derivatives(folder, compiled)


def reset_caches() -> None:
    """Forget the serialized functions, derivatives and compiled libraries this process
    loaded (after `make derive` or a change of $TRIPFINGER_CACHE in a long-lived process)."""
    for cached in (_rhs_function, _function, _derivatives):
        cached.cache_clear()
