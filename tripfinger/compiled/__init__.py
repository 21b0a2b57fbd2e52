"""The compiled model: a model folder's files and trust, the per-user compile cache, the C
integrator (csrc/), and the loaded library with its CasADi functions."""
