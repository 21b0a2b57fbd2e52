"""Two fingers against three: the spin about the opposition axis that a pair cannot hold.

The paper's case for a third finger (Sec. II, and the equilibrium conditions it contrasts
with the pair-finger work [11]–[13]) is that two opposed fingertips exert no torque about
the line through their contact centres, so the object's spin about that line is not
controlled; the third finger adds it. This module measures that claim:

1. settle a grasp (three fingers: 10 s of Table I; two fingers: 10 s of the two-finger model
   from Table I's middle and thumb posture; docs/model.md §9: settled means |v| < 1e-3);
2. give the object a spin ω0 about the opposition axis n = (x_0m − x_0t)/|x_0m − x_0t|,
   w = Rᵀ n ω0 in the object frame, made consistent with the rolling constraints
   (docs/model.md §9, `state.project_velocity`);
3. run 5 s and measure θ(t) = ∫ (R w)·n(t) dt, n(t) from the kinematics at every sample.

`run_spin_set` runs fingers {2, 3} × twist damping {on, off} × ω0 {0.5, 2} rad/s and writes
a table and a plot; `register` adds `tripfinger spin`, which also runs the experiment of
tripfinger/studies/gravity.py (Table I under gravity) into the same folder.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.integrate import cumulative_trapezoid

from ..run import stick
from ..run.modes import modes_at
from ..base.errors import ConfigError, RunFailed
from ..plotting.figures import FigureOutput
from ..compiled.model import Model, load
from ..config.params import Params, from_dict, pack
from ..config.schema import FINGERS_ALIAS, schema
from ..run.settling import THRESHOLD
from ..run.result import Result
from ..run.simulate import simulate
from ..config.state import R_from_quat, mass_matrix, project_velocity, velocity_indices
from ..storage.results import check_out_files as _check_out

SETTLE_T = 10.0          # s, the settling run before a spin
SPIN_T = 5.0             # s, the spin run
SETTLED_SPEED = THRESHOLD   # |v| threshold of "settled" (tripfinger/run/settling.py)
OMEGAS = (0.5, 2.0)      # rad/s
FINGER_COUNTS = (3, 2)
STOP_FRACTION = 0.05     # "stopped": |θ̇| stays below this fraction of the achieved rate
SPIN_FILES = ("spin.csv", "spin.md", "spin.png")

def spin_files(figures: FigureOutput) -> tuple[str, ...]:
    """SPIN_FILES with the figure in `figures`' format."""
    return SPIN_FILES[:2] + (figures.name("spin"),)


COLUMNS = ("fingers", "twist_damping", "omega0", "achieved_rate", "peak_angle", "t_peak",
           "t_stop", "angle_5s", "final_rate", "max_turn_back", "status",
           "certificate_passed", "balance_residual")


class NotSettledError(RunFailed):
    """The settling run ended with a status other than success or with |v| above threshold."""


# ---------------------------------------------------------------- parameters and states

# The opposing pair whose centre line is the opposition axis: the pair model's two fingers.
PAIR = schema(FINGERS_ALIAS[2]).fingers


def base_params(fingers: int, model: str | None = None,
                contact: dict[str, Any] | None = None) -> Params:
    """Table I for three fingers; Table I's middle and thumb for two (docs/model.md §9).
    `model` (a shipped name or a model folder) replaces the three-finger side: its defaults,
    and it must hold the pair's two fingers, whose tips define the opposition axis.
    `contact`: contact.* values (e.g. contact.model = "coulomb"), the same for both hands."""
    contact = dict(contact or {})
    other = sorted(k for k in contact if not k.startswith("contact."))
    if other:
        raise ConfigError(f"--set {other[0]}: spin takes contact.* settings only (the same for "
                          "both hands); the hands themselves are Table I's")
    if model is None or fingers == 2:
        return from_dict({"fingers": fingers}, contact)
    P = from_dict({"model": {"name": model}}, contact)
    missing = [f for f in PAIR if f not in {g.name for g in P.hand}]
    if missing:
        raise ConfigError(f"--model {model!r}: spin turns the object about the axis through the "
                          f"{' and '.join(PAIR)} tips; the model has no {', '.join(missing)}")
    return P


def twist_damping_off(params: Params) -> Params:
    """The same run with η_j = 0 for every finger (no torsional damping at the contacts)."""
    return params.with_values(**{f"{f.name}.eta": 0.0 for f in params.hand})


def settled_state(params: Params, t_end: float = SETTLE_T,
                  threshold: float = SETTLED_SPEED) -> np.ndarray:
    """The end state of a `t_end` run from `params`' initial state; checks |v| < threshold.

    The `dissipated` integral is reset to 0, so the spin run's ∫dissipation counts from its
    own start.
    """
    res = simulate(params, t_end=t_end)
    if res.status != "success":
        raise NotSettledError(f"settling run ({params.model_name}, {t_end:g} s) ended with "
                              f"{res.status}: {res.message}")
    speed = float(res.speed[-1])
    if not speed < threshold:
        raise NotSettledError(f"settling run ({params.model_name}, {t_end:g} s) did not "
                              f"settle: |v| = {speed:.3g} >= {threshold:g}")
    if params.contact.coulomb:   # the spin starts from a grasp whose contacts all stick
        stick.require_all_stick(modes_at(res.model, res.y[-1]), float(res.t[-1]),
                                "tripfinger spin (the settled grasp)")
    x = res.x[-1].copy()
    for integral in ("dissipated", "friction_work"):   # counted from the spin run's start
        if integral in res.model.state:
            x[res.model.state[integral].slice] = 0.0
    return x


def opposition_axis(kin: dict[str, np.ndarray]) -> np.ndarray:
    """n = (x_0m − x_0t)/|x_0m − x_0t|: unit vector from the thumb's to the middle tip centre."""
    d = np.ravel(kin[f"x0_{PAIR[0]}"]) - np.ravel(kin[f"x0_{PAIR[1]}"])
    return d / np.linalg.norm(d)


def opposition_axes(model: Model, X: np.ndarray, p: np.ndarray) -> np.ndarray:
    """n(t) for every row of X (samples × nx), in one mapped call of the kinematics."""
    f = model.function("kinematics").map(X.shape[0], "serial")
    res = f.call({"x": np.ascontiguousarray(X.T), "p": p})
    d = np.asarray(res[f"x0_{PAIR[0]}"]) - np.asarray(res[f"x0_{PAIR[1]}"])
    return (d / np.linalg.norm(d, axis=0)).T


@dataclass(frozen=True)
class SpinStart:
    x: np.ndarray            # the state with the consistent spin
    requested: np.ndarray    # requested w (object frame) [rad/s]
    achieved_rate: float     # (R w0)·n after the projection [rad/s]
    achieved_speed: float    # |v0| after the projection
    residual_requested: float  # |A v_req| before the projection [m/s]


def spin_start(model: Model, params: Params, x: np.ndarray, omega0: float) -> SpinStart:
    """Add a spin ω0 about n to the object of state x; project onto A v = 0 (docs/model.md §9)."""
    p = pack(params, model.manifest)
    kin = model.kinematics(x, p)
    n = opposition_axis(kin)
    R = R_from_quat(x[model.state["object.quat"].slice])
    vi = velocity_indices(model)
    w_req = R.T @ n * omega0
    v_req = x[vi].copy()
    v_req[-3:] += w_req
    A = kin["A"]
    v0 = project_velocity(mass_matrix(model, kin, params), A, v_req)
    out = x.copy()
    out[vi] = v0
    return SpinStart(x=out, requested=w_req, achieved_rate=float((R @ v0[-3:]) @ n),
                     achieved_speed=float(np.linalg.norm(v0)),
                     residual_requested=float(np.linalg.norm(A @ v_req)))


def spin_angle(result: Result, p: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """θ̇ = (R w)·n(t) and θ(t) = ∫₀ᵗ θ̇ dt (cumulative trapezoid), unwrapped by construction."""
    model = result.model
    p = result.p if p is None else p
    n = opposition_axes(model, result.x, p)
    Rs = np.array([R_from_quat(q) for q in result.state("object.quat")])
    rate = np.einsum("tij,tj,ti->t", Rs, result.state("object.w"), n)
    return rate, cumulative_trapezoid(rate, result.t, initial=0.0)


# ---------------------------------------------------------------- one spin run

@dataclass
class SpinRun:
    fingers: int
    twist_damping: bool
    omega0: float
    achieved_rate: float
    t: np.ndarray
    rate: np.ndarray
    theta: np.ndarray
    result: Result = field(repr=False)

    @property
    def status(self) -> str:
        return self.result.status

    @property
    def certificate(self):
        return self.result.certificate

    @property
    def i_peak(self) -> int:
        return int(np.argmax(np.abs(self.theta)))

    @property
    def peak_angle(self) -> float:
        """θ at the largest |θ| (signed) [rad]."""
        return float(self.theta[self.i_peak])

    @property
    def t_peak(self) -> float:
        return float(self.t[self.i_peak])

    @property
    def final_angle(self) -> float:
        return float(self.theta[-1])

    @property
    def final_rate(self) -> float:
        return float(self.rate[-1])

    @property
    def t_stop(self) -> float | None:
        """First time after which |θ̇| stays ≤ STOP_FRACTION·|achieved rate| (None: never)."""
        above = np.flatnonzero(np.abs(self.rate) > STOP_FRACTION * abs(self.achieved_rate))
        if above.size == 0:
            return float(self.t[0])
        if above[-1] == len(self.t) - 1:
            return None
        return float(self.t[above[-1] + 1])

    @property
    def max_turn_back(self) -> float:
        """Largest fall of θ below its running maximum [rad] (0 for a monotone angle)."""
        return float(np.max(np.maximum.accumulate(self.theta) - self.theta))

    def row(self) -> dict[str, Any]:
        c = self.certificate
        return {"fingers": self.fingers, "twist_damping": "on" if self.twist_damping else "off",
                "omega0": self.omega0, "achieved_rate": self.achieved_rate,
                "peak_angle": self.peak_angle, "t_peak": self.t_peak, "t_stop": self.t_stop,
                "angle_5s": self.final_angle, "final_rate": self.final_rate,
                "max_turn_back": self.max_turn_back, "status": self.status,
                "certificate_passed": bool(c.passed), "balance_residual": c.balance_residual}


def run_spin(params: Params, x_settled: np.ndarray, omega0: float,
             t_end: float = SPIN_T) -> SpinRun:
    """One spin experiment from a settled state (twist damping as in `params`)."""
    if not np.isfinite(omega0):
        raise ConfigError(f"omega0 = {omega0!r}: must be a finite number (rad/s)")
    model = load(params.model_name)   # the rolling model: spin_start projects onto A v = 0
    if params.contact.coulomb:        # a stuck Coulomb grasp: the same rows (run/stick.py)
        coulomb = load(params.model_name, "coulomb")
        start = spin_start(model, params, stick.rolling_state(coulomb, model, x_settled), omega0)
        x0 = stick.with_rolling_state(coulomb, model, x_settled, start.x)
    else:
        start = spin_start(model, params, x_settled, omega0)
        x0 = start.x
    res = simulate(params, t_end=t_end, x0=x0)
    rate, theta = spin_angle(res)
    damped = any(f.eta > 0 for f in params.hand)
    return SpinRun(fingers=params.fingers, twist_damping=damped, omega0=float(omega0),
                   achieved_rate=start.achieved_rate, t=res.t, rate=rate, theta=theta,
                   result=res)


def spin_runs(settled: dict[int, np.ndarray] | None = None,
              omegas: tuple[float, ...] = OMEGAS,
              progress=None, model: str | None = None,
              contact: dict[str, Any] | None = None) -> list[SpinRun]:
    """fingers {3, 2} × twist damping {on, off} × ω0; settled[fingers] reuses a settled state;
    `model` replaces the three-finger side, `contact` sets both hands' contact (base_params)."""
    settled = dict(settled or {})
    runs = []
    for fingers in FINGER_COUNTS:
        base = base_params(fingers, model, contact)
        if fingers not in settled:
            settled[fingers] = settled_state(base)
        for damped in (True, False):
            params = base if damped else twist_damping_off(base)
            for w0 in omegas:
                run = run_spin(params, settled[fingers], w0)
                if progress is not None:
                    progress(run)
                runs.append(run)
    return runs


# ---------------------------------------------------------------- files

def _fmt(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def markdown_table(rows: list[dict[str, Any]], columns: tuple[str, ...]) -> str:
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(_fmt(r[c]) for c in columns) + " |" for r in rows]
    return "\n".join(lines) + "\n"


@dataclass
class SpinTable:
    runs: list[SpinRun]
    paths: dict[str, Path]

    @property
    def rows(self) -> list[dict[str, Any]]:
        return [r.row() for r in self.runs]

    def markdown(self) -> str:
        return markdown_table(self.rows, COLUMNS)

    def find(self, fingers: int, twist_damping: bool, omega0: float) -> SpinRun:
        for r in self.runs:
            if (r.fingers, r.twist_damping, r.omega0) == (fingers, twist_damping, omega0):
                return r
        raise KeyError((fingers, twist_damping, omega0))


def plot_spin(runs: list[SpinRun], path: Path, figures: FigureOutput | None = None) -> None:
    """θ(t) of every run, one figure: linear panel for all, and a zoom on three fingers."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 5.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax_all, ax_three = fig.subplots(1, 2)
    colors = {(2, 0.5): "tab:blue", (2, 2.0): "tab:orange", (3, 0.5): "tab:green",
              (3, 2.0): "tab:red"}
    for r in runs:
        style = "-" if r.twist_damping else "--"
        label = (f"{r.fingers} fingers, ω0 = {r.omega0:g} rad/s, twist damping "
                 f"{'on' if r.twist_damping else 'off'}")
        color = colors.get((r.fingers, r.omega0))
        ax_all.plot(r.t, r.theta, style, color=color, label=label, lw=1.4)
        if r.fingers != 2:
            ax_three.plot(r.t, 1e3 * r.theta, style, color=color, label=label, lw=1.4)
    ax_all.set(xlabel="t [s]", ylabel="θ about the opposition axis [rad]",
               title="spin ω0 about n: all eight runs")
    ax_all.set_yscale("symlog", linthresh=1e-2)
    ax_all.grid(True, alpha=0.3)
    ax_three.set(xlabel="t [s]", ylabel="θ [mrad]", title="three fingers (zoom, first 1 s)",
                 xlim=(0, 1.0))
    ax_three.grid(True, alpha=0.3)
    fig.legend(*ax_all.get_legend_handles_labels(), loc="outside lower center", ncol=2,
               fontsize=8)
    (figures or FigureOutput()).save(fig, path)


def write_spin(runs: list[SpinRun], out_dir: Path,
               figures: FigureOutput | None = None) -> dict[str, Path]:
    figures = figures or FigureOutput()
    out_dir.mkdir(parents=True, exist_ok=True)
    names = spin_files(figures)
    paths = {n: out_dir / n for n in names}
    rows = [r.row() for r in runs]
    with open(paths["spin.csv"], "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
    paths["spin.md"].write_text(
        "# Spin about the opposition axis (θ in rad, rates in rad/s, times in s)\n\n"
        + markdown_table(rows, COLUMNS))
    plot_spin(runs, paths[names[2]], figures)
    return paths


def run_spin_set(out_dir: str | Path, *, overwrite: bool = False,
                 settled: dict[int, np.ndarray] | None = None, progress=None,
                 figures: FigureOutput | None = None, model: str | None = None,
                 contact: dict[str, Any] | None = None) -> SpinTable:
    """The eight spin runs; writes spin.csv, spin.md and spin.png (or the format of
    `figures`) into out_dir."""
    out_dir = Path(out_dir)
    figures = figures or FigureOutput()
    _check_out(out_dir, spin_files(figures), overwrite)
    runs = spin_runs(settled, progress=progress, model=model, contact=contact)
    return SpinTable(runs=runs, paths=write_spin(runs, out_dir, figures))
