"""Why a grasp is stable: Jacobians, the linearisation and its spectrum, the exact
equilibrium, tuning, the grasp matrix, force closure and stiffness."""
