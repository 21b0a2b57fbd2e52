"""Build-time derivation of a hand's model (the paper's and others) (SymPy → CasADi → C).

Pipeline: hand file (hands/*.toml, read by hand.py) → kinematics → contact → constraints →
energy → controller → equations → codegen (sx.py) → model_folder. The runtime (tripfinger/)
never imports this package.
"""
import os
import sys

# SymPy memoises expression construction and differentiation in LRU caches of 1000 entries by
# default; a hand's derivation revisits far more than that, and an unbounded cache derives the
# paper's hand about 1.5× faster (same expressions: the cache only returns equal objects). SymPy
# reads the size once, at its first import, so this applies only if nothing imported it before.
if "sympy" not in sys.modules:
    os.environ.setdefault("SYMPY_CACHE_SIZE", "none")
