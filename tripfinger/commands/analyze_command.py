"""`tripfinger analyze DIR [--time T | --every S] [--mu MU]`: grasp analysis of a result folder.

At the last sample (or the one nearest --time T, or one sample every S seconds) of any
result: the grasp matrix and hand Jacobian, their ranks, the internal-force split of the
run's contact forces, force closure, μ_min, Ferrari–Canny ε (L1, L∞) and the grasp stiffness
(tripfinger.analysis.report). Writes analysis.json and a figure (analysis.png, or as --fig-format
says) into the folder and lists them in its summary. docs/README-analysis.md explains it.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis import closure
from ..storage import results
from ..analysis.report import DEFAULT_MU, analyse_sample, choose_mu
from ..base.errors import ConfigError
from ..plotting.figures import FigureOutput, from_args
from ..plotting.plots import _figure
from ..storage.resultdir import add_files, write_bytes_fully
from ..analysis.stability import sample_index
from .arguments import common_options, figure_options

ANALYSIS_JSON = "analysis.json"
FIGURE_STEM = "analysis"
CONTACT_MODEL = ("point contact with friction (PCWF): normal spring force (21) and the two "
                 "rolling multipliers per contact, Coulomb cone |λ| ≤ μ f; the model's twist "
                 "term (22) is a damper that transmits no moment at rest, so no torsional "
                 "friction is counted")


def sample_indices(t: np.ndarray, time: float | None, every: float | None) -> list[int]:
    """The samples analysed: nearest --time, one per --every seconds, or the last."""
    if every is None:
        return [sample_index(t, time)]
    if not np.isfinite(every) or every <= 0:
        raise ConfigError(f"--every {every!r}: must be a positive number of seconds")
    grid = np.arange(t[0], t[-1] + every * 1e-9, every)
    return sorted({int(np.argmin(np.abs(t - s))) for s in grid})


def squeeze(model: Any, y: np.ndarray, basis: np.ndarray, grasping: float) -> dict | None:
    """The ΔD∞ force components (docs/model.md §8) as contact forces: how much of them lies
    in null(G), and their size against the grasping force Σ f_j (three-finger model only)."""
    if "Delta_f_" + model.fingers[0] not in model.outputs:
        return None
    d = []
    for f in model.fingers:
        d.append(y[model.outputs[f"Delta_f_{f}"].slice][0])
        d += [y[model.outputs[f"Delta_lambda_{a}_{f}"].slice][0]
              for a in model.faces[f]["tangents"]]
    d = np.array(d)
    norm = float(np.linalg.norm(d))
    inside = float(np.linalg.norm(basis.T @ d))
    return {"delta_D_force": d, "norm_N": norm,
            "internal_share": inside / norm if norm > 0 else None,
            "against_grasping_force": norm / grasping if grasping > 0 else None}


def analyze(folder: str | Path, time: float | None = None, every: float | None = None,
            mu: float | None = None, edges: int = closure.DEFAULT_EDGES, write: bool = True,
            figures: FigureOutput | None = None, progress: bool = False) -> dict[str, Any]:
    """Analyse a result folder; with `write`, add analysis.json and the figure to it."""
    folder = Path(folder)
    res = results.load(folder)
    model = res.model
    if res.x.shape[1] != model.nx:
        raise ConfigError(f"{str(folder)!r}: its state has {res.x.shape[1]} entries, the "
                          f"{model.name} model {model.nx}; re-run the simulation")
    if mu is not None and (not np.isfinite(mu) or mu < 0):
        raise ConfigError(f"--mu {mu!r}: must be a finite number ≥ 0")
    mu_val, mu_source = choose_mu(res.params, mu)
    p = res.p
    ks = sample_indices(res.t, time, every)
    samples = []
    for n, k in enumerate(ks):
        d = analyse_sample(model, res.x[k], p, res.y[k], res.params, mu_val, edges,
                           with_stiffness=every is None)
        d = {"time": float(res.t[k]), **d}
        d["squeeze"] = squeeze(model, res.y[k], d["internal_basis"], d["grasping_force"])
        samples.append(d)
        if progress:
            print(f"\ranalyze: {n + 1}/{len(ks)} samples (t = {res.t[k]:.3g} s)", end="",
                  file=sys.stderr, flush=True)
    if progress:
        print(file=sys.stderr)
    data = {"model": model.name, "folder": str(folder), "fingers": list(model.fingers),
            "mu": mu_val, "mu_source": mu_source,
            "contact_model": CONTACT_MODEL, "cone_edges": edges,
            "torque_scale": "ρ = the largest distance from the object's centre to a contact "
                            "centre (per sample: torque_scale, m); wrenches are (f, τ/ρ)",
            "samples": samples}
    if write:
        write_files(folder, data, figures or FigureOutput())
    return data


def figure(data: dict[str, Any]):
    """One sample: the contact forces, balancing and internal parts per component. Several:
    ε_L1, ε_L∞, μ_min and the internal-force norm along the run."""
    s = data["samples"]
    if len(s) == 1:
        fig = _figure(7.0, 3.6)
        ax = fig.add_subplot(111)
        c = np.asarray(s[0]["contact_force"])
        xs = np.arange(c.size)
        for off, key, label in ((-0.27, "contact_force", "run"), (0.0, "balancing_force",
                                "balancing"), (0.27, "internal_force", "internal")):
            ax.bar(xs + off, np.asarray(s[0][key]), 0.27, label=label)
        ax.set_xticks(xs, [f"{n[0]} {c_}" for n in data["fingers"]
                           for c_ in ("f", "λa", "λb")], rotation=45, fontsize=8)
        ax.set_ylabel("contact force [N]")
        ax.set_title(f"{data['model']} at t = {s[0]['time']:.3g} s: ε_L1 = "
                     f"{s[0]['epsilon_L1']:.3g}, ε_L∞ = {s[0]['epsilon_Linf']:.3g} (μ = "
                     f"{data['mu']:g})", fontsize=9)
        ax.legend(fontsize=8)
        return fig
    t = [d["time"] for d in s]
    fig = _figure(7.0, 6.0)
    axs = fig.subplots(3, 1, sharex=True)
    axs[0].plot(t, [d["epsilon_L1"] for d in s], label="ε_L1")
    axs[0].plot(t, [d["epsilon_Linf"] for d in s], label="ε_L∞")
    axs[0].set_ylabel(f"ε (μ = {data['mu']:g})")
    axs[0].legend(fontsize=8)
    axs[1].plot(t, [np.nan if d["mu_min_closure"] is None else d["mu_min_closure"]
                    for d in s], label="μ_min")
    axs[1].axhline(data["mu"], color="k", lw=0.8, ls="--", label="μ")
    axs[1].set_ylabel("μ for closure")
    axs[1].legend(fontsize=8)
    axs[2].plot(t, [d["internal_norm"] for d in s], label="|internal|")
    axs[2].plot(t, [d["balancing_norm"] for d in s], label="|balancing|")
    axs[2].set_ylabel("contact force [N]")
    axs[2].set_xlabel("t [s]")
    axs[2].legend(fontsize=8)
    return fig


def write_files(folder: Path, data: dict[str, Any], figures: FigureOutput) -> list[Path]:
    fig = figure(data)
    text = results.dumps(data).encode()
    return add_files(folder, {
        ANALYSIS_JSON: lambda tmp: write_bytes_fully(tmp, text),
        figures.name(FIGURE_STEM): lambda tmp: fig.savefig(tmp, format=figures.format,
                                                            dpi=figures.dpi)})


def summary_lines(d: dict[str, Any]) -> list[str]:
    lines = [f"{d['model']}: μ = {d['mu']:g} ({d['mu_source']}), {d['cone_edges']} cone edges"]
    for s in d["samples"][:1] + d["samples"][1:][-1:]:
        mu_min = "never" if s["mu_min_closure"] is None else f"{s['mu_min_closure']:.4g}"
        lines.append(f"  t = {s['time']:.4g} s: rank G {s['rank']['grasp_matrix']}, internal "
                     f"dim {s['internal_dim']}, |internal| {s['internal_norm']:.4g} N of "
                     f"|c| {np.linalg.norm(s['contact_force']):.4g} N; force closure "
                     f"{'yes' if s['force_closure'] else 'no'} (μ_min {mu_min}); ε_L1 "
                     f"{s['epsilon_L1']:.4g}, ε_L∞ {s['epsilon_Linf']:.4g}")
    return lines


def _cmd_analyze(args: argparse.Namespace) -> int:
    folder = Path(args.dir)
    if not folder.is_dir():
        raise ConfigError(f"{str(folder)!r}: no such result folder")
    figures = from_args(args)
    results.check_writable(folder)
    d = analyze(folder, args.time, args.every, args.mu, args.edges, figures=figures,
                progress=sys.stderr.isatty() and not args.quiet)
    if d["mu_source"].startswith("default"):
        print(f"tripfinger: note: {d['mu_source']}", file=sys.stderr)
    if not args.quiet:
        print("\n".join(summary_lines(d)))
        print(f"  wrote {folder}/: {ANALYSIS_JSON} {figures.name(FIGURE_STEM)}")
    return 0


def _edges(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not 3 <= n <= 64:
        raise argparse.ArgumentTypeError(f"{n}: the cone needs 3 to 64 edges")
    return n


def register(subparsers: Any) -> None:
    """Add `tripfinger analyze DIR [--time T | --every S] [--mu MU] [--edges M]`."""
    p = subparsers.add_parser(
        "analyze", parents=[common_options(), figure_options()], help="grasp matrix, internal forces, force closure, ε and stiffness",
        description="Grasp analysis at the last sample of a result folder (or the one nearest "
                    "--time, or every --every seconds): grasp matrix, hand Jacobian, internal "
                    "forces, force closure and the smallest μ for it, Ferrari–Canny ε (L1, "
                    "L∞), grasp stiffness. Writes analysis.json and analysis.png into the "
                    f"folder. μ: --mu, else the run's contact.mu_static, else {DEFAULT_MU:g}.")
    p.add_argument("dir", metavar="DIR", help="a result folder written by `tripfinger simulate`")
    when = p.add_mutually_exclusive_group()
    when.add_argument("--time", type=float, metavar="T", help="sample time [s] (default: last)")
    when.add_argument("--every", type=float, metavar="S",
                      help="one sample every S seconds along the run (no stiffness)")
    p.add_argument("--mu", type=float, metavar="MU", help="friction coefficient")
    p.add_argument("--edges", type=_edges, default=closure.DEFAULT_EDGES, metavar="M",
                   help=f"edges of each linearised friction cone (default "
                        f"{closure.DEFAULT_EDGES})")
    p.set_defaults(func=_cmd_analyze)


__all__ = ["analyze", "register", "ANALYSIS_JSON"]
