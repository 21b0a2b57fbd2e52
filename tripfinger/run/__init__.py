"""One closed-loop run: the integration in compiled code, contact modes, output checks,
the energy certificate (45) and what "settled" means."""
