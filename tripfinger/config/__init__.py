"""A run's configuration: parameters parsed and checked against the model's manifest, the
grasped object's geometry, initial grasps by inverse kinematics and the initial state."""
