"""`tripfinger stability DIR`: the closed loop's spectrum at a state of a result folder.

The loop is linearised at the last sample (or the one nearest --time T) with the run-time
state Jacobian (tripfinger.analysis.jacobians) on the constraint-consistent tangent space
(tripfinger.analysis.linearize). Counted and explained: the zero eigenvalues (the equilibrium
manifold from the rank of the static equations, and Jordan partners), the slowest decay
rate, the fastest mode, each mode's participation by state block; the exact equilibrium
nearby (tripfinger.analysis.equilibrium) and the creep. Writes stability.json and eigenvalues.png
into the folder. docs/README-stability.md explains the numbers.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as sl
from matplotlib.figure import Figure

from . import equilibrium as eqm
from ..storage import results
from ..base.errors import ConfigError
from .jacobians import Derivatives, derivatives
from .linearize import EPS, Modes, Tangent, block_shares, modes, tangent_at, zero_tolerance
from ..compiled.model import Model
from ..plotting.figures import FigureOutput, legend_outside
from ..plotting.plots import _figure
from ..storage.resultdir import add_files, write_bytes_fully
from ..run import stick
from ..run.settling import THRESHOLD as SETTLED
from ..config.state import R_from_quat

STABILITY_JSON = "stability.json"
EIGENVALUES_STEM = "eigenvalues"
EIGENVALUES_PNG = EIGENVALUES_STEM + ".png"   # the default format
VELOCITY_SHARE = 0.1   # a mode "is seen in |v|" when it carries ≥ 10 % of the sample's velocity


@dataclass(frozen=True)
class Linearisation:
    model: Model
    x: np.ndarray
    p: np.ndarray
    tangent: Tangent
    J: np.ndarray          # reduced Jacobian (nz × nz)
    modes: Modes


def linearise(model: Model, x: np.ndarray, p: np.ndarray,
              deriv: Derivatives | None = None) -> Linearisation:
    """J_r = P (∂f/∂x) T at (x, p) and its modes."""
    deriv = deriv or derivatives(str(model.dir))
    jac = deriv.jac_x(x, p)
    tan = tangent_at(model, deriv, x, p, jac)
    J = tan.P @ jac @ tan.T
    return Linearisation(model, x, p, tan, J, modes(J))


def numerical_rank(M: np.ndarray, rel: float | None = None) -> tuple[int, float]:
    """Rank with threshold rel·σ_max; rel defaults to max(shape)·eps (numpy's rule)."""
    s = sl.svdvals(M)
    tol = (max(M.shape) * EPS if rel is None else rel) * (s[0] if s.size else 0.0)
    return int((s > tol).sum()), float(tol)


def gap(M: np.ndarray, rank: int) -> list[float]:
    """The smallest kept and the largest dropped singular value."""
    s = sl.svdvals(M)
    return [float(s[rank - 1]) if rank else float("inf"),
            float(s[rank]) if rank < s.size else 0.0]


def jordan_partners(J: np.ndarray) -> int:
    """dim(range J ∩ null J): the zero eigenvalues beyond the geometric ones in blocks of 2.

    Computed from principal angles between range(J) and null(J) (cosines within √eps of 1),
    which stays well conditioned where rank(J²) would not.
    """
    U, s, _ = sl.svd(J)
    r, _ = numerical_rank(J)
    N0 = sl.null_space(J, rcond=max(J.shape) * EPS)
    if N0.shape[1] == 0 or r == 0:
        return 0
    cos = sl.svdvals(U[:, :r].T @ N0)
    return int((cos > 1 - np.sqrt(EPS)).sum())


def zero_count(lin: Linearisation, at_eq: Linearisation) -> dict[str, Any]:
    """n_zero (at lin's state) and n_zero_predicted: the manifold's dimension from the static
    equations and the Jordan partners, both at the exact equilibrium `at_eq` (off it, the
    singular values that vanish on the manifold are lifted by ~|v| and the rank is not
    sharp: a weak but real stiffness, such as a smooth object's, cannot be told from them)."""
    lam = lin.modes.eigenvalues
    tol = zero_tolerance(lin.J)
    tan = at_eq.tangent
    K = at_eq.J[tan.blocks["velocity"]][:, tan.static]
    # numpy's max(shape)·eps·σ_max: at Newton's equilibrium (max |v̇| < 1e-9) the singular
    # values that vanish on the manifold are at rounding (the gap is recorded)
    rank_static, rank_tol = numerical_rank(K)
    manifold = K.shape[1] - rank_static
    partners = jordan_partners(at_eq.J)
    return {
        "n_zero": int((np.abs(lam) < tol).sum()),
        "zero_tolerance": tol,
        "zero_tolerance_reason": "sqrt(eps)·ρ(J_r): a zero eigenvalue in a 2×2 Jordan block "
                                 "moves by ~sqrt(eps)·‖J‖ under rounding, a simple one by "
                                 "eps·‖J‖",
        "n_zero_predicted": manifold + partners,
        "n_zero_predicted_terms": {
            "equilibrium_manifold": {
                "value": manifold,
                "unknowns": int(K.shape[1]),
                "static_rank": int(rank_static),
                "rank_threshold": float(rank_tol),
                "singular_values_at_gap": [float(v) for v in gap(K, rank_static)],
                "why": f"{K.shape[1]} unknowns at v = 0 (configuration in tangent coordinates "
                       f"and N̂) minus rank {rank_static} of the static equations' Jacobian "
                       f"∂v̇/∂(q, x, θ, N̂) at the equilibrium (threshold max(shape)·eps·σ_max = "
                       f"{rank_tol:.3g}; "
                       f"singular values kept/dropped at the gap: "
                       f"{gap(K, rank_static)[0]:.3g} / {gap(K, rank_static)[1]:.3g})"},
            "jordan_partners": {
                "value": partners,
                "why": "dim(range J_r ∩ null J_r) at the equilibrium found by Newton: a "
                       "velocity that moves the state along the manifold at constant speed "
                       "(a 2×2 Jordan block at 0), the creep"},
            "excluded_structural": {
                "value": 0,
                "why": "not in the tangent space: ∫dissipation (no equation depends on it, "
                       "a structural zero) and the quaternion norm (eigenvalue −2α); the "
                       "A v ≠ 0 directions decay at −α"},
        },
    }


def mode_record(lin: Linearisation, i: int) -> dict[str, Any]:
    lam = lin.modes.eigenvalues[i]
    return {"re": float(lam.real), "im": float(lam.imag),
            "participation": block_shares(lin.tangent, lin.modes.participation[:, i])}


def slowest_index(lin: Linearisation, tol: float, shares: np.ndarray | None = None,
                  share_min: float = 0.0) -> int | None:
    """The non-zero mode with the smallest −Re λ (and a velocity share ≥ share_min)."""
    lam = lin.modes.eigenvalues
    v = np.ones(len(lam)) if shares is None else shares
    ok = np.where((np.abs(lam) >= tol) & (v >= share_min))[0]
    return int(ok[np.argmin(-lam[ok].real)]) if ok.size else None


def velocity_shares(lin: Linearisation, x_eq: np.ndarray) -> np.ndarray:
    """Each mode's share of the sample's velocity: |c_i r_i^v| / Σ_j |c_j r_j^v| with the
    modal coordinates c = L^H P (x − x_eq) (in the units of |v|, the `speed` output)."""
    md, tan = lin.modes, lin.tangent
    c = md.left.conj().T @ (tan.P @ (lin.x - x_eq))
    part = np.linalg.norm(md.right[tan.blocks["velocity"]] * c, axis=0)
    return part / max(part.sum(), np.finfo(float).tiny)


def spectrum(lin: Linearisation, at_eq: Linearisation) -> dict[str, Any]:
    """The spectral part of stability.json (at_eq: the linearisation at the equilibrium)."""
    lam = lin.modes.eigenvalues
    zeros = zero_count(lin, at_eq)
    tol = zeros["zero_tolerance"]
    shares = velocity_shares(lin, at_eq.x)
    i_slow = slowest_index(lin, tol)
    i_seen = slowest_index(lin, tol, shares, VELOCITY_SHARE)
    i_fast = int(np.argmax(np.abs(lam.imag)))

    def rec(i: int) -> dict[str, Any]:
        return dict(mode_record(lin, i), velocity_share=float(shares[i]))

    out: dict[str, Any] = {"eigenvalues": [[float(z.real), float(z.imag)] for z in lam]}
    out.update(zeros)
    out["slowest_decay_rate"] = float(-lam[i_slow].real) if i_slow is not None else None
    out["slowest_mode"] = rec(i_slow) if i_slow is not None else None
    out["slowest_velocity_mode"] = dict(rec(i_seen), velocity_share_min=VELOCITY_SHARE) \
        if i_seen is not None else None
    out["fastest_mode"] = rec(i_fast)
    out["modes"] = [rec(i) for i in range(len(lam))]
    out["blocks"] = {k: [lin.tangent.labels[j] for j in range(s.start, s.stop)]
                     for k, s in lin.tangent.blocks.items()}
    return out


def creep(lin: Linearisation, eq: eqm.Equilibrium, tol: float) -> dict[str, Any]:
    """The sample's velocity split into the zero-eigenvalue (Jordan) part and the decaying
    modes, through the modal coordinates of x − x_eq."""
    tan, md = lin.tangent, lin.modes
    dz = tan.P @ (lin.x - eq.x)
    c = md.left.conj().T @ dz
    iv = tan.blocks["velocity"]
    zero = np.abs(md.eigenvalues) < tol
    v_zero = md.right[iv][:, zero] @ c[zero]
    v_decay = md.right[iv][:, ~zero] @ c[~zero]
    return {"speed": float(np.linalg.norm(dz[iv])),
            "velocity_from_zero_modes": float(np.linalg.norm(v_zero)),
            "velocity_from_decaying_modes": float(np.linalg.norm(v_decay)),
            "interpretation": "velocity_from_zero_modes ≫ velocity_from_decaying_modes means a "
                              "drift along the equilibrium manifold that no mode damps "
                              "(a Jordan partner), not a slow approach"}


def rotation_about(lin: Linearisation, axis_world: np.ndarray) -> dict[str, float]:
    """Is turning the object about `axis_world` (joints, position and N̂ fixed) a direction
    of the equilibrium manifold at lin's state (an equilibrium)?

    static_residual: |K d| / (‖K‖ |d|) for that direction d of the static unknowns (0 when
    the turn keeps v̇ = 0 to first order); angle_to_manifold: the angle between d and
    null(K) [rad] (0: the manifold contains it; π/2: orthogonal).
    """
    tan = lin.tangent
    K = lin.J[tan.blocks["velocity"]][:, tan.static]
    R = R_from_quat(lin.x[lin.model.state["object.quat"].slice])
    z = np.zeros(tan.nz)
    theta = tan.blocks["object"].start + 3
    z[theta:theta + 3] = R.T @ (axis_world / np.linalg.norm(axis_world))
    d = z[tan.static]
    N = sl.null_space(K, rcond=max(K.shape) * EPS)
    inside = np.linalg.norm(N.T @ d) if N.size else 0.0
    return {"static_residual": float(np.linalg.norm(K @ d) / (sl.norm(K, 2) * np.linalg.norm(d))),
            "angle_to_manifold": float(np.arccos(min(1.0, inside / np.linalg.norm(d))))}


def analyse(model: Model, x: np.ndarray, p: np.ndarray) -> dict[str, Any]:
    """stability.json's content for state x of `model` with parameter vector p."""
    deriv = derivatives(str(model.dir))
    lin = linearise(model, x, p, deriv)
    eq = eqm.find(model, deriv, x, p)
    eq_lin = linearise(model, eq.x, p, deriv)
    out = spectrum(lin, eq_lin)
    out["equilibrium"] = {"residual_max_vdot": eq.residual, "converged": eq.converged,
                          "iterations": eq.iterations, "distance": eq.distance}
    out["equilibrium"]["eigenvalues_near_zero"] = [
        [float(z.real), float(z.imag)] for z in eq_lin.modes.eigenvalues
        if abs(z) < out["zero_tolerance"]]
    if "mode_inputs" in model.manifest:   # Coulomb contact, in the sample's modes
        held = stick.modes_hold(model, eq.x, p)
        out["equilibrium"]["modes_hold"] = held
        out["equilibrium"]["is_in_these_modes"] = bool(eq.converged and all(
            h["holds"] for h in held.values()))
    out["creep"] = creep(lin, eq, out["zero_tolerance"])
    return out


def sample_index(t: np.ndarray, time: float | None) -> int:
    if time is None:
        return len(t) - 1
    if not np.isfinite(time) or time < t[0] or time > t[-1]:
        raise ConfigError(f"--time {time!r}: outside the run's samples [{t[0]:g}, {t[-1]:g}] s")
    return int(np.argmin(np.abs(t - time)))


def figure(data: dict[str, Any]) -> Figure:
    """The eigenvalues figure: the complex plane on symmetric-log axes."""
    lam = np.array(data["eigenvalues"])
    fig = _figure(6.5, 5.0)
    ax = fig.add_subplot(111)
    zero = np.hypot(lam[:, 0], lam[:, 1]) < data["zero_tolerance"]
    ax.scatter(lam[~zero, 0], lam[~zero, 1], s=18, label="modes")
    ax.scatter(lam[zero, 0], lam[zero, 1], s=30, marker="x", color="k",
               label=f"counted zero ({int(zero.sum())}, |λ| < {data['zero_tolerance']:.2g})")
    if data["slowest_mode"]:
        s = data["slowest_mode"]
        ax.scatter([s["re"]], [s["im"]], s=80, facecolors="none", edgecolors="r",
                   label=f"slowest decay {data['slowest_decay_rate']:.4g} s⁻¹")
    lin = max(1e-3, data["zero_tolerance"])
    ax.set_xscale("symlog", linthresh=lin)
    ax.set_yscale("symlog", linthresh=lin)
    ax.axvline(0, color="0.7", lw=0.8)
    ax.axhline(0, color="0.7", lw=0.8)
    ax.set_xlabel("Re λ [1/s]")
    ax.set_ylabel("Im λ [1/s]")
    ax.set_title(f"{data['model']} at t = {data['time']:.4g} s")
    legend_outside(ax, fontsize=8, max_cols=2)
    return fig


def plot(data: dict[str, Any], path: Path, figures: FigureOutput | None = None) -> Path:
    """The eigenvalues figure written to `path` (atomically, in `figures`' format)."""
    return (figures or FigureOutput()).save(figure(data), path)


def add_to_folder(folder: Path, data: dict[str, Any],
                  figures: FigureOutput | None = None) -> list[Path]:
    """Add stability.json and the eigenvalues figure (in `figures`' format) to an existing
    result folder: under its lock, each file atomically, both listed in its summary.json
    (`resultdir.add_files`)."""
    figures = figures or FigureOutput()
    fig = figure(data)
    text = results.dumps(data).encode()
    return add_files(folder, {
        STABILITY_JSON: lambda tmp: write_bytes_fully(tmp, text),
        figures.name(EIGENVALUES_STEM): lambda tmp: fig.savefig(tmp, format=figures.format,
                                                                dpi=figures.dpi)})


ENERGY_TERMS = ("K", "P", "V_g", "phi", "V_N", "dissipation")
TREND_WINDOW = 2.0   # s of trajectory before the analysed sample


def creep_trend(res: Any, k: int, window: float = TREND_WINDOW) -> dict[str, Any] | None:
    """From the samples in [t_k − window, t_k]: the slope of ln|v| (≈ −slowest rate for a
    decaying tail, ≈ 0 for the drift) and the mean power of each energy term [W]."""
    t = res.t
    # samples at rest (|v| = 0, e.g. a run's first sample) have no logarithm
    m = (t >= t[k] - window) & (t <= t[k]) & (res.speed > 0)
    if m.sum() < 10 or t[k] - t[m][0] < window / 2:
        return None
    out: dict[str, Any] = {"window_s": float(t[k] - t[m][0]),
                           "ln_speed_slope": float(np.polyfit(t[m], np.log(res.speed[m]), 1)[0])}
    i0 = int(np.nonzero(m)[0][0])
    span = t[k] - t[i0]
    power = {}
    for name in ENERGY_TERMS:
        if name in res.names():
            y = np.asarray(res[name]).ravel()
            power[name] = float(np.mean(y[m])) if name == "dissipation" else \
                float((y[k] - y[i0]) / span)
    out["mean_power_W"] = power
    return out


def coulomb_contact(modes: dict[str, str]) -> dict[str, Any]:
    """stability.json's "contact" entry of a Coulomb sample in these modes (a slipping sample
    is refused by stick.linear_view): the modes and which equations are linearised."""
    off = [f for f, m in modes.items() if m == "separated"]
    how = ("every contact sticks: the rolling model's equations" if not off else
           f"the Coulomb model in these modes: {', '.join(off)} separated (its rows released, "
           "no force), the others sticking")
    return {"model": "coulomb", "modes": modes, "all_stick": not off, "linearised": how}


def stability(folder: str | Path, time: float | None = None, write: bool = True,
              figures: FigureOutput | None = None) -> dict[str, Any]:
    """Analyse a result folder at its last sample (or the one nearest `time`); with `write`,
    add stability.json and the eigenvalues figure (in `figures`' format) to it."""
    folder = Path(folder)
    res = results.load(folder)
    k = sample_index(res.t, time)
    model = res.model   # the model the folder was run with (a name or a derived model's folder)
    if res.x.shape[1] != model.nx:
        raise ConfigError(f"{str(folder)!r}: its state has {res.x.shape[1]} entries, the "
                          f"{model.name} model {model.nx}; re-run the simulation")
    if not np.all(np.isfinite(res.x[k])):
        raise ConfigError(f"{str(folder)!r}: the state at t = {res.t[k]:.6g} s is not finite "
                          f"(the run's status: {res.status}); choose a finite sample with --time")
    x, p = res.x[k], res.p
    data = {"model": model.name, "folder": str(folder), "time": float(res.t[k]),
            "speed_at_time": float(res.speed[k]),
            "at_rest": bool(res.speed[k] < SETTLED), "settled_threshold": SETTLED,
            "same_model_build": res.manifest_hash == model.hash}
    if res.params.contact.coulomb:
        model, x, p, modes = stick.linear_view(res.params, model, x, res.y[k], float(res.t[k]),
                                               "tripfinger stability")
        data["contact"] = coulomb_contact(modes)
    data.update(analyse(model, x, p))
    data["creep"]["trend"] = creep_trend(res, k)
    if write:
        add_to_folder(folder, data, figures)
    return data


def summary_lines(d: dict[str, Any]) -> list[str]:
    f = d["fastest_mode"]
    e = d["equilibrium"]
    return [f"{d['model']} at t = {d['time']:.4g} s (|v| = {d['speed_at_time']:.3g}): "
            f"{len(d['eigenvalues'])} eigenvalues, {d['n_zero']} zero (|λ| < "
            f"{d['zero_tolerance']:.2g}; predicted {d['n_zero_predicted']})",
            f"  slowest decay rate {d['slowest_decay_rate']:.5g} 1/s; fastest mode "
            f"{f['re']:.4g} ± {abs(f['im']):.4g}i 1/s",
            f"  equilibrium: residual {e['residual_max_vdot']:.3g}, distance "
            + ", ".join(f"{k} {v:.3g}" for k, v in e["distance"].items()),
            f"  creep: |v| from zero modes {d['creep']['velocity_from_zero_modes']:.3g}, from "
            f"decaying modes {d['creep']['velocity_from_decaying_modes']:.3g}"] + (
            [f"  contacts (coulomb): {d['contact']['linearised']}"] if "contact" in d else []) + (
            [f"  no equilibrium in these modes nearby: {mode_breaks(e['modes_hold'])}"]
            if "is_in_these_modes" in e and not e["is_in_these_modes"] else [])


def mode_breaks(held: dict[str, dict]) -> str:
    """Which contacts' modes do not hold at the equilibrium found, in words."""
    words = []
    for f, h in held.items():
        if h["holds"]:
            continue
        if h["mode"] == "separated":
            words.append(f"{f} would penetrate (Δr = {h['delta_r_m']:.3g} m)")
        elif h["mode"] == "stick":
            words.append(f"{f} outside its cone (|λ| = {h['tangential_force_N']:.3g} N, "
                         f"μ_s f = {h['mu_static'] * h['normal_force_N']:.3g} N)")
    return "; ".join(words) or "Newton did not converge"


def not_at_rest(d: dict[str, Any]) -> str | None:
    """The warning for a sample that is still moving (|v| at or above the settled threshold):
    the linearisation is then taken at a state on a trajectory, not at an equilibrium, and its
    eigenvalues (a negative slowest decay rate among them) describe the motion near that
    state. None at rest."""
    if d["at_rest"]:
        return None
    return (f"not at rest: |v| = {d['speed_at_time']:.3g} at t = {d['time']:.4g} s is above "
            f"the settled threshold {d['settled_threshold']:g}; the state is still moving, so "
            "the eigenvalues describe the linearisation there, not an equilibrium's stability "
            "(choose a later --time or a longer run)")


__all__ = ["stability", "analyse", "linearise", "Linearisation"]
