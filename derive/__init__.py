"""Build-time derivation of a hand's model (the paper's and others) (SymPy → CasADi → C).

Pipeline: hand file (hands/*.toml, read by hand.py) → kinematics → contact → constraints →
energy → controller → equations → codegen. The runtime (tripfinger/) never imports this package.
"""
