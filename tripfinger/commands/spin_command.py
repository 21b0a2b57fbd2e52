"""`tripfinger spin [--out DIR]`: two fingers against three, and Table I under gravity, into
one folder (the studies themselves: tripfinger/studies/spin.py and gravity.py)."""
from __future__ import annotations

import sys
from pathlib import Path

from ..base.errors import ConfigError, RunFailed
from ..plotting.figures import all_names, from_args
from ..run.limits import describe_over_runs, over_runs
from ..storage.outfolder import check_replaceable
from ..storage.resultdir import building, locked
from ..storage.results import check_out_files as _check_out
from ..studies.gravity import GRAVITY_FILES, gravity_files, run_gravity
from ..studies.spin import (FINGER_COUNTS, OMEGAS, SPIN_FILES, SpinRun, base_params,
                            run_spin_set, spin_files)
from .arguments import common_options, figure_options, parse_set


def _check_folder(out: Path, overwrite: bool) -> None:
    """The whole --out folder is replaced: it may hold only spin's own files."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a directory")
    known = SPIN_FILES + GRAVITY_FILES + all_names("spin") + all_names("spin_gravity")
    check_replaceable(out, overwrite, known=known)
    _check_out(out, (), overwrite)


def cmd_spin(args) -> int:
    out = Path(args.out)
    figures = from_args(args)
    files = spin_files(figures) + gravity_files(figures)
    model = getattr(args, "model", None)
    contact = parse_set(args.set or [])
    for fingers in FINGER_COUNTS:   # an unknown model, one without the pair, a bad --set: exit 2
        base_params(fingers, model, contact)
    _check_folder(out, args.overwrite)

    quiet = getattr(args, "quiet", False)
    from tqdm import tqdm
    # on a terminal: a bar over the spin runs and the gravity run (stderr); -q: nothing
    bar = tqdm(total=len(FINGER_COUNTS) * 2 * len(OMEGAS) + 1, unit="run", desc="spin",
               file=sys.stderr, disable=quiet or not sys.stderr.isatty(), dynamic_ncols=True)

    def progress(r: SpinRun) -> None:
        bar.update(1)
        if not quiet:
            tqdm.write(f"fingers {r.fingers}, twist damping {'on ' if r.twist_damping else 'off'}"
                       f", ω0 {r.omega0:g} rad/s: achieved {r.achieved_rate:.4g} rad/s, peak "
                       f"{r.peak_angle:.4g} rad, θ(5 s) {r.final_angle:.4g} rad, {r.status}",
                       file=sys.stdout)

    with bar, locked(out):  # built beside --out, renamed into place when complete
        _check_folder(out, args.overwrite)
        with building(out) as staged:
            table = run_spin_set(staged, overwrite=True, progress=progress, figures=figures,
                                 model=model, contact=contact)
            s = run_gravity(staged, overwrite=True, figures=figures)
            bar.update(1)
    bad = [r for r in table.runs if r.status != "success"]
    for rec in over_runs([r.result.warnings for r in table.runs]):
        print(f"tripfinger: warning: {describe_over_runs(rec, len(table.runs), 'spin runs')} "
              "(docs/model.md §12)", file=sys.stderr)
    if not quiet:
        print(f"gravity {tuple(s['gravity'])}: {s['message']}; sag Δz = "
              f"{s['sag_z_end_mm']:.3g} mm at t = {s['t_end']:.4g} s; certificate passed = "
              f"{s['certificate']['passed']}")
        print(f"wrote {', '.join(str(out / n) for n in files)}")
    if bad:
        raise RunFailed(f"spin: {len(bad)} of {len(table.runs)} runs ended with a status other "
                        f"than success ({', '.join(sorted({r.status for r in bad}))}); see "
                        f"{out / 'spin.csv'}")
    return 0


def register(subparsers) -> None:
    """Add `tripfinger spin [--out DIR] [--overwrite]` to an argparse subparsers object."""
    p = subparsers.add_parser(
        "spin", parents=[common_options(), figure_options()], help="spin about the opposition axis: two fingers against three; and gravity",
        description="Runs fingers {2, 3} x twist damping {on, off} x omega0 {0.5, 2} rad/s "
                    "from settled grasps and Table I under gravity; writes spin.csv, spin.md, "
                    "spin.png, gravity.json, gravity.md, spin_gravity.png.")
    p.add_argument("--out", default="results/spin", metavar="DIR",
                   help="output directory (default: results/spin)")
    p.add_argument("--overwrite", action="store_true", help="replace existing output files")
    p.add_argument("--model", metavar="NAME|DIR",
                   help="the hand to spin against the pair instead of three_finger (it must "
                        "have the pair's two fingers; the gravity run stays Table I's)")
    p.add_argument("--set", metavar="KEY=VALUE", action="append",
                   help="a contact setting for every spin run and its settled grasp, e.g. "
                        "--set contact.model=coulomb --set contact.mu_static=1.0 (contact.* "
                        "only; the gravity run stays Table I's)")
    p.set_defaults(func=cmd_spin)
