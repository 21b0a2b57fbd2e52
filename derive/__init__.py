"""Build-time derivation of the triple-finger model (SymPy → CasADi → C).

Pipeline: hand file (hands/*.toml, read by hand.py) → kinematics → contact → constraints → energy → controller →
equations → codegen. The runtime (tripfinger/) never imports this package.
"""
