"""Build-time derivation of the triple-finger model (SymPy → CasADi → C).

Pipeline: hand (data) → kinematics → contact → constraints → energy → controller →
equations → codegen. The runtime (tripfinger/) never imports this package.
"""
