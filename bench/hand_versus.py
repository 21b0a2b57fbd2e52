"""`make bench-hand HAND=<hand file>`: a derived hand against the shipped model it describes.

The paper's hand can be written in hand-file format 2 (general chains, its numbers folded into
the expressions as exact rationals) or taken from its URDF. Such a hand must run as fast as
the shipped `three_finger`, whose link numbers are run-time parameters. This derives HAND into
a temporary folder and runs bench/versus.py's measurements on both models in this checkout,
alternating them in separate processes (one compile cache, compiled before timing): Table I
for 5 s at the default tolerances, each model with its own Table I parameters, and the
right-hand side in a C loop and from Python, medians and their ratio.

Both must reach the same Table I state, to 1e-9 of the final state's largest entry, with a
passing certificate, or the comparison is refused (versus.compare): right-hand sides that
differ by rounding only may take a few steps more or fewer, but their trajectories differ by
far less than the integrator's rtol 1e-8; a different model (a link length or an inertia
off) differs by far more.

    .venv/bin/python bench/hand_versus.py --hand examples/hands/three_finger_format2.toml
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import versus

ROOT = versus.ROOT


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--hand", required=True, help="the hand file to derive")
    ap.add_argument("--against", default="three_finger", help="the shipped model it describes")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cache = tmp / "cache"
        cache.mkdir(mode=0o700)
        derived = tmp / "derived"
        print(f"deriving {args.hand} ...", flush=True)
        # derived with the cache the probes use: the trust record of the folder lives there
        subprocess.run([sys.executable, "-m", "tripfinger.commands.cli", "derive", "--hand",
                        args.hand, "--out", str(derived), "-q"], check=True, cwd=ROOT,
                       env=dict(os.environ, TRIPFINGER_CACHE=str(cache)))
        print(f"load average at start {os.getloadavg()[0]:.2f}; old = {args.against} "
              f"(shipped), new = {args.hand} (derived)")
        print(f"| models | measure | {args.against} | {args.hand} | derived / shipped |")
        print("|---|---|---|---|---|")
        runs = versus.alternate({"old": (ROOT, cache, args.against),
                                 "new": (ROOT, cache, str(derived))},
                                versus.cloop_library(tmp), args.repeats)
        ok = versus.compare("derived vs shipped", runs)
        print(f"load average at end {os.getloadavg()[0]:.2f}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
