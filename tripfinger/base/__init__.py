"""Foundations every layer uses and that know no physics: the typed errors and exit codes,
the bounded reader of user files, atomic writes, units, checked values, the version."""
