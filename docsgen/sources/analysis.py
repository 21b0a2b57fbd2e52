"""docs/README-analysis.md: `tripfinger analyze` on Table I (10 s, at the end and along the
run), on the two-finger grasp, and a poses sweep with `--analyze` whose final-state ε colours
a map. Every number is read from analysis.json, summary.json or the sweep's runs.parquet."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from docsgen.markers import DocsError
from docsgen.output import Output, run_cli
from docsgen import tolerance as tol
from docsgen.tables import Table

ROOT = Path(__file__).resolve().parents[2]
EVERY = 0.25          # s between the samples of ε along Table I
POSES_NUM = 5         # points per axis of the poses sweep (examples/poses.toml has 7)
COMMAND = ("tripfinger simulate --t-end 10 --out R && tripfinger analyze R && tripfinger "
           f"analyze R --every {EVERY:g}; tripfinger simulate --fingers 2 --t-end 10 --out R2 "
           "&& tripfinger analyze R2; tripfinger sweep --config examples/poses.toml --analyze "
           f"--set axes.grasp.rotvec[0].num={POSES_NUM} --set axes.grasp.rotvec[2].num="
           f"{POSES_NUM} --out S")



# How far a re-run may move each number (tests/test_analysis.py reads it from analysis.json):
# the same run analysed again, deterministic numerics.
TOLERANCE = tol.Tolerances(
    default=tol.close(1e-9, "the same run analysed again: deterministic linear algebra",
                      abs=1e-12),
    overrides={
        "t1_G_internal t1_wrench_mismatch": tol.below(
            1e-12, "rounding-level: sums of O(1 N) terms, ~1e-16 N"),
        "t1_balancing_N": tol.below(1e-6, "the creep's inertial force at rest (~1e-8 N)"),
        "t1_KA_* t1_Ko_* t1_Kq_* t1_manifold_angle_*": tol.close(
            1e-6, "finite differences: their truncation moves with the state's rounding"),
    })
def read(folder: Path) -> dict:
    return json.loads((folder / "analysis.json").read_text(encoding="utf-8"))


def final_numbers(d: dict, prefix: str, full: bool = True) -> dict:
    """The numbers of one analysed sample (analysis.json's last sample); `full`: with the
    stiffness and the ΔD∞ squeeze (Table I)."""
    s = d["samples"][-1]
    c = np.asarray(s["contact_force"])
    out = {f"{prefix}_rank_G": s["rank"]["grasp_matrix"],
           f"{prefix}_rank_Jh": s["rank"]["hand_jacobian"],
           f"{prefix}_internal_dim": s["internal_dim"],
           f"{prefix}_internal_N": s["internal_norm"],
           f"{prefix}_balancing_N": s["balancing_norm"],
           f"{prefix}_contact_N": float(np.linalg.norm(c)),
           f"{prefix}_grasping_N": s["grasping_force"],
           f"{prefix}_closure": "yes" if s["force_closure"] else "no",
           f"{prefix}_mu_needed": s["mu_needed"], f"{prefix}_mu_needed_finger": s["mu_needed_finger"],
           f"{prefix}_mu_min": "never" if s["mu_min_closure"] is None else s["mu_min_closure"],
           f"{prefix}_eps_L1": s["epsilon_L1"], f"{prefix}_eps_Linf": s["epsilon_Linf"],
           f"{prefix}_up_per_unit": s["up_force_per_unit_normal"],
           f"{prefix}_up_N": s["up_force_resisted_N"],
           f"{prefix}_rho_mm": 1e3 * s["torque_scale"],
           f"{prefix}_wrench_mismatch": s["net_wrench_mismatch"],
           f"{prefix}_G_internal": s["G_internal_residual"]}
    if s["mu_min_closure"] is not None:
        lo, hi = s["mu_min_closure_exact_cone_bracket"]
        out[f"{prefix}_mu_min_exact_lo"] = lo
    if full:
        mc = s["manifold_comparison"]
        out.update({f"{prefix}_manifold_dim": mc["manifold_dim_N_hat_held"],
                    f"{prefix}_manifold_rank": mc["manifold_object_rank"],
                    f"{prefix}_manifold_angle_min": float(min(mc["angles_to_softest_deg"])),
                    f"{prefix}_manifold_angle_max": float(max(mc["angles_to_softest_deg"]))})
    if full and "object_stiffness_eigenvalues" in s:
        w = np.asarray(s["object_stiffness_eigenvalues"])
        lam = np.sort(np.asarray(s["constrained_stiffness_eigenvalues"]))
        kn = np.asarray(s["contact_stiffness"])
        out.update({f"{prefix}_kn_min": float(kn.min()), f"{prefix}_kn_max": float(kn.max()),
                    f"{prefix}_Ko_min": float(w.min()), f"{prefix}_Ko_max": float(w.max()),
                    f"{prefix}_KA_n": int(lam.size), f"{prefix}_soft": s["soft_directions"],
                    f"{prefix}_KA_stiff_min": float(lam[s["soft_directions"]:].min()),
                    f"{prefix}_KA_stiff_max": float(lam.max()),
                    f"{prefix}_KA_soft_max": float(np.abs(lam[:s["soft_directions"]]).max()),
                    f"{prefix}_Kq_min": float(np.linalg.eigvalsh(s["joint_stiffness"]).min()),
                    f"{prefix}_Kq_max": float(np.linalg.eigvalsh(s["joint_stiffness"]).max())})
    sq = s.get("squeeze")
    if full and sq:
        dc = np.asarray(sq["delta_D_force"])
        out.update({f"{prefix}_squeeze_N": sq["norm_N"],
                    f"{prefix}_squeeze_internal_pct": 100 * sq["internal_share"],
                    f"{prefix}_squeeze_vs_grasp_pct": 100 * sq["against_grasping_force"],
                    f"{prefix}_Dl_Xm": float(dc[4]), f"{prefix}_Dl_Xt": float(dc[7])})
    return out


def along_numbers(d: dict) -> dict:
    """ε, closure and μ_min along Table I (analysis.json of --every)."""
    s = d["samples"]
    t = np.array([x["time"] for x in s])
    e1 = np.array([x["epsilon_L1"] for x in s])
    closed = np.array([x["force_closure"] for x in s])
    mu = np.array([np.nan if x["mu_min_closure"] is None else x["mu_min_closure"] for x in s])
    if not closed.any():
        raise DocsError("Table I is never force-closed along the run; the docs say otherwise")
    k1 = int(np.argmin(np.abs(t - 1.0)))
    return {"along_n": int(t.size), "along_every": EVERY,
            "along_closed": int(closed.sum()),
            "along_eps0": float(e1[0]), "along_eps1s": float(e1[k1]),
            "along_eps_min": float(e1.min()), "along_eps_min_t": float(t[np.argmin(e1)]),
            "along_eps_max": float(e1.max()), "along_eps_max_t": float(t[np.argmax(e1)]),
            "along_mu_min_max": float(np.nanmax(mu)),
            "along_internal_max": float(max(x["internal_norm"] for x in s)),
            "along_balancing_max": float(max(x["balancing_norm"] for x in s))}


def sweep_map(out: Output, df) -> None:
    """The poses sweep's final ε_L1 over the two rotation axes, three and two fingers; runs
    that did not settle (still creeping at t_end) are crossed."""
    from matplotlib.figure import Figure
    x, y = "grasp.rotvec[2]", "grasp.rotvec[0]"
    fig = Figure(figsize=(8.4, 3.8), layout="constrained")
    axs = fig.subplots(1, 2)
    vmax = float(np.nanmax(df["grasp_epsilon_L1"]))
    for ax, f in zip(axs, (3, 2)):
        g = df[df["fingers"] == f]
        xs, ys = np.unique(g[x].to_numpy(float)), np.unique(g[y].to_numpy(float))
        Z = np.full((ys.size, xs.size), np.nan)
        Z[np.searchsorted(ys, g[y]), np.searchsorted(xs, g[x])] = g["grasp_epsilon_L1"]
        dx, dy = (xs[1] - xs[0]) / 2, (ys[1] - ys[0]) / 2
        im = ax.imshow(Z, origin="lower", cmap="viridis", vmin=0, vmax=vmax,
                       extent=(xs[0] - dx, xs[-1] + dx, ys[0] - dy, ys[-1] + dy),
                       aspect="auto", interpolation="nearest")
        moving = g[g["class"] != "converged"]
        ax.scatter(moving[x], moving[y], marker="x", c="w", s=30, label="not settled")
        ax.set_xlabel(x + " [rad]")
        ax.set_ylabel(y + " [rad]")
        ax.set_title(f"{f} fingers: final ε_L1 (×: not settled by t_end)", fontsize=9)
    fig.colorbar(im, ax=axs[1], label="ε_L1")
    fig.savefig(out.figure("analysis-poses-epsilon.png"), dpi=150)


def sweep_numbers(df) -> dict:
    """Per finger count: runs, converged, force-closed at the end, the final ε_L1's range."""
    out = {}
    for f in (2, 3):
        g = df[df["fingers"] == f]
        out[f"poses_f{f}_runs"] = int(len(g))
        out[f"poses_f{f}_converged"] = int((g["class"] == "converged").sum())
        out[f"poses_f{f}_closed"] = int(g["grasp_force_closure"].fillna(False).sum())
        out[f"poses_f{f}_eps_min"] = float(g["grasp_epsilon_L1"].min())
        out[f"poses_f{f}_eps_max"] = float(g["grasp_epsilon_L1"].max())
    g3 = df[df["fingers"] == 3]
    out["poses_f3_mu_min_max"] = float(g3["grasp_mu_min"].max())
    conv = g3[g3["class"] == "converged"]["grasp_epsilon_L1"]
    out["poses_f3_conv_eps_min"] = float(conv.min())
    out["poses_f3_conv_eps_max"] = float(conv.max())
    return out


def produce(out: Output) -> None:
    import pandas as pd
    w = out.work
    R, R2, S = w / "R", w / "R2", w / "S"
    run_cli("-q", "simulate", "--t-end", "10", "--out", str(R), cwd=w)
    run_cli("-q", "analyze", str(R), cwd=w)
    shutil.copyfile(R / "analysis.png", out.figure("analysis-table1.png"))
    d = read(R)
    out.set("mu", d["mu"])
    out.set("edges", d["cone_edges"])
    out.update(final_numbers(d, "t1"))
    run_cli("-q", "analyze", str(R), "--every", f"{EVERY:g}", cwd=w)
    shutil.copyfile(R / "analysis.png", out.figure("analysis-table1-along.png"))
    out.update(along_numbers(read(R)))
    run_cli("-q", "simulate", "--fingers", "2", "--t-end", "10", "--out", str(R2), cwd=w)
    run_cli("-q", "analyze", str(R2), cwd=w)
    out.update(final_numbers(read(R2), "f2", full=False))
    run_cli("sweep", "--config", "examples/poses.toml", "--analyze", "--out", str(S),
            "--workers", "2", "-q", "--set", f"axes.grasp.rotvec[0].num={POSES_NUM}",
            "--set", f"axes.grasp.rotvec[2].num={POSES_NUM}", cwd=ROOT)
    df = pd.read_parquet(S / "runs.parquet")
    sweep_map(out, df)
    out.update(sweep_numbers(df))


# The tables the docs show whole (docsgen/tables.py): their layout here, their numbers
# from the runs above; the record stores both and `make docs` fills them in.
TABLES = {
    "at_10s": Table(
        ["quantity", "value"],
        [["rank G, rank J_h",
              "{t1_rank_G:d}, {t1_rank_Jh:d}"]]
        + [["internal-force dimension 9 − rank G",
              "{t1_internal_dim:d}"]]
        + [["contact forces \\|c\\|, internal, balancing",
              "{t1_contact_N:.4g} N, {t1_internal_N:.4g} N, {t1_balancing_N:.2g} N"]]
        + [["grasping force Σ f_j",
              "{t1_grasping_N:.4g} N"]]
        + [["\\|G · internal\\| (rounding)",
              "{t1_G_internal:.2g} N"]]
        + [["\\|G c + twist − the run's net contact wrench\\|",
              "{t1_wrench_mismatch:.2g}"]]
        + [["force closure at μ = {mu:.2g}",
              "{t1_closure}"]]
        + [["μ the run's own forces need, max_j \\|λ_j\\|/f_j (finger)",
              "{t1_mu_needed:.3g} ({t1_mu_needed_finger})"]]
        + [["smallest μ for closure (exact cone at least)",
              "{t1_mu_min:.3g} ({t1_mu_min_exact_lo:.3g})"]]
        + [["ε_L1, ε_L∞ (ρ = {t1_rho_mm:.3g} mm)",
              "{t1_eps_L1:.3g}, {t1_eps_Linf:.3g}"]]
        + [["largest +Z force per unit normal force; with the largest normal force",
              "{t1_up_per_unit:.3g}; {t1_up_N:.3g} N"]]),
}
