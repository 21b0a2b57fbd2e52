"""The closed loop's right-hand side as a serialized CasADi function (rhs.casadi).

The runtime (tripfinger/analysis/jacobians.py) loads it with `casadi.Function.load` and forms the
state Jacobian, the parameter Jacobian and second derivatives on demand, without SymPy.
CasADi's serializer writes the expression graph in construction order and no clock or
address, so the file is a function of the derivation alone (byte-identical across runs and
PYTHONHASHSEED values; test_generated_current diffs it like the C sources).
"""
from __future__ import annotations

import hashlib
from pathlib import Path

import casadi as ca

SERIALIZED = "rhs.casadi"


def write_serialized(rhs: ca.Function, target: Path) -> dict:
    """Write `rhs` (inputs x, p; output xdot) to target/rhs.casadi; its manifest entry."""
    path = target / SERIALIZED
    rhs.save(str(path))
    return {"file": SERIALIZED, "function": rhs.name(), "inputs": rhs.name_in(),
            "outputs": rhs.name_out(), "format": f"casadi {ca.__version__} Function.save",
            "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}
