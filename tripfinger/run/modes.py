"""Contact-mode switching of a Coulomb run (docs/model.md §15): what each located guard event
turns into, the consistency of the modes, the transition record and the chattering stop.

The compiled integrator locates every mode guard (the model's validity records of status
"transition") like any validity event; this module decides the new modes at that instant,
writes them into the parameter vector's mode inputs, and the integration restarts from the
same state (the state is continuous across every switch: no impulse, no jump in E).

    stick→slip      the finger slips, its slip direction d the static force's λ/|λ|
    slip, fast/slow the slip speed crossed HOLD_SPEED: the friction direction follows u/|u|
                    above it and is held (d ← u/|u|) below it; no change of mode
    slip→stick      the held slip velocity reversed along d (its speed is below HOLD_SPEED):
                    if the static cone holds the force then needed, stick, and remove the
                    remaining relative velocity (an inelastic stop, its kinetic energy counted
                    as dissipated); else slip on from rest in the consistent direction
    touch→separated the normal force reached 0
    separated→touch Δr > 0 and the normal force law positive: stick if the relative
                    velocity is below the stop speed and the cone holds, else slip along u

After each change every sticking contact's cone |λ_j| ≤ μ_s f_j is re-checked with the new
modes (releasing one contact changes the others' forces); the worst violator slips, until all
hold.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from ..config import state as tf_state
from ..compiled.model import Model
from ..config.paramtypes import ParamValues

MODE_NAMES = ("stick", "slip", "separated")
STICK, SLIP, SEPARATED = 0, 1, 2


def modes_at(model: Model, y: np.ndarray) -> dict[str, str]:
    """Each finger's contact mode ("stick", "slip", "separated") in one output sample y of a
    Coulomb model (its `mode_<finger>` outputs)."""
    return {f: MODE_NAMES[int(round(float(y[model.outputs[f"mode_{f}"].slice][0])))]
            for f in model.fingers}

def mode_input_offsets(model: Model, key: str) -> dict[str, int]:
    """Each finger's entry `key` ("mode", "mu_static", "slip_direction", ...) in a Coulomb
    model's parameter vector (manifest "mode_inputs")."""
    by = {e["name"]: e["offset"] for e in model.manifest["mode_inputs"]["layout"]}
    return {f: by[f"{f}.{key}"] for f in model.fingers}


def mode_offsets(model: Model) -> dict[str, int]:
    """Each finger's mode entry in a Coulomb model's parameter vector."""
    return mode_input_offsets(model, "mode")


def with_modes(model: Model, p: np.ndarray, modes: dict[str, str]) -> np.ndarray:
    """A copy of the parameter vector p with the named fingers' mode inputs set ("stick",
    "slip", "separated")."""
    out = np.array(p, dtype=float)
    for f, i in mode_offsets(model).items():
        if f in modes:
            out[i] = float(MODE_NAMES.index(modes[f]))
    return out


def rows_of(model: Model, finger: str) -> list[int]:
    """The rows of A (manifest "constraints") that belong to `finger`'s contact."""
    return [k for k, lab in enumerate(model.manifest["constraints"]) if lab.endswith(f"_{finger}")]


def lambda_offsets(model: Model, finger: str) -> list[int]:
    """The output offsets of `finger`'s tangential contact forces λ (its rows of A)."""
    labels = model.manifest["constraints"]
    return [model.outputs[f"lambda_{labels[k]}"].offset for k in rows_of(model, finger)]


def cone(model: Model, y: np.ndarray, p: np.ndarray, finger: str) -> tuple[np.ndarray, float]:
    """(λ_j, μ_s f_j) of `finger` in the outputs y at parameters p: its tangential force and
    the static cone's limit on it (f_j the normal force law, positive while pressing)."""
    mu_s = p[mode_input_offsets(model, "mu_static")[finger]]
    return y[lambda_offsets(model, finger)], mu_s * float(y[model.outputs[f"f_law_{finger}"].offset])


def holding_rows(model: Model, p: np.ndarray) -> np.ndarray:
    """The rows of A that hold at parameters p: all of them for the rolling model; for a
    Coulomb model those of the contacts whose mode input is stick (a slipping or separated
    contact's rows are released, docs/model.md §15)."""
    n = len(model.manifest["constraints"])
    if "mode_inputs" not in model.manifest:
        return np.arange(n)
    stuck = [f for f, i in mode_offsets(model).items() if int(round(float(p[i]))) == STICK]
    return np.array(sorted(k for f in stuck for k in rows_of(model, f)), dtype=int)


# A run that switches CHATTER_COUNT times within CHATTER_WINDOW seconds stops as
# "chattering": 32 switches in 10 µs is switching at over 3 MHz, far above the fastest motion
# of the model (Jacobian eigenvalues ≈ 8500 rad/s, README-bench), so it is an accumulation of
# switches (Zeno-like), not dynamics.
CHATTER_COUNT = 32
CHATTER_WINDOW = 1e-5
# Held/aligned switches of a slip direction are counted apart: TURN_COUNT of them within
# CHATTER_WINDOW is a slip speed hovering at HOLD_SPEED without end.
TURN_COUNT = 100
# Gauss–Seidel rounds of the slip directions when several contacts start slipping at once.
ALIGN_STEPS = 6


@dataclass
class Switcher:
    """The mode state of one Coulomb run; `p` (the packed parameters) is updated in place."""

    model: Model
    params: ParamValues
    p: np.ndarray
    rtol: float
    atol: float
    transitions: list[dict] = field(default_factory=list)
    refreshes: int = 0
    kinetic_loss: float = 0.0     # J removed by _stick_velocity
    recent: deque = field(default_factory=lambda: deque(maxlen=CHATTER_COUNT))
    turns: deque = field(default_factory=lambda: deque(maxlen=TURN_COUNT))

    def __post_init__(self) -> None:
        m = self.model
        self.i_mode = mode_offsets(m)
        self.i_mu_s = mode_input_offsets(m, "mu_static")
        self.i_d = mode_input_offsets(m, "slip_direction")
        self.i_mu_k = mode_input_offsets(m, "mu_kinetic")
        self.i_align = mode_input_offsets(m, "align")
        sd = m.manifest["slip_direction"]
        self.hold_speed = sd["hold_speed"]
        self.rows = {f: lambda_offsets(m, f) for f in m.fingers}

    # --- reading ---------------------------------------------------------------------------
    def modes(self) -> dict[str, int]:
        return {f: int(round(self.p[i])) for f, i in self.i_mode.items()}

    def _y(self, x: np.ndarray, p: np.ndarray | None = None) -> np.ndarray:
        return self.model.outputs_of(x, self.p if p is None else p)

    def _get(self, y: np.ndarray, name: str) -> np.ndarray:
        return y[self.model.outputs[name].slice]

    def _cone(self, y: np.ndarray, f: str) -> tuple[np.ndarray, float]:
        """(λ_j, μ_s f_j) of finger f in the outputs y."""
        return cone(self.model, y, self.p, f)

    # --- writing ---------------------------------------------------------------------------
    def _set(self, t: float, f: str, mode: int, d: np.ndarray | None, kind: str) -> None:
        old = self.modes()[f]
        self.p[self.i_mode[f]] = float(mode)
        if d is not None:
            n = float(np.linalg.norm(d))
            self.p[self.i_d[f]:self.i_d[f] + 2] = d / n if n > 0 else (1.0, 0.0)
        if old != mode:
            self.transitions.append({"t": t, "finger": f, "from": MODE_NAMES[old],
                                     "to": MODE_NAMES[mode], "cause": kind})

    def align(self, x: np.ndarray, fingers: list[str]) -> None:
        """Set the held slip directions of `fingers` (starting to slip from rest) to the
        consistent direction: the d with u̇(d) = c d, c ≥ 0, so that the slip grows along
        its own friction direction. u̇ is affine in the held d (φ = μ_k f d):
        u̇(d) = a − μ_k f S d, with a and the 2 × 2 compliance S (other contacts' rows
        included) read off the generated terms at d = 0, e₁, e₂. Then
        d = (cI + μ_k f S)⁻¹ a with |d| = 1: |(cI + μ_k f S)⁻¹ a| falls with c, and is ≥ 1 at
        c = 0 exactly when the static cone cannot hold (|S⁻¹a| ≥ μ_k f). A few Gauss–Seidel
        rounds when several contacts start at once."""
        for _ in range(ALIGN_STEPS if len(fingers) > 1 else 1):
            for f in fingers:
                d = self._consistent_direction(x, f)
                if d is not None:
                    self.p[self.i_d[f]:self.i_d[f] + 2] = d

    def _consistent_direction(self, x: np.ndarray, f: str) -> np.ndarray | None:
        terms = self.model.function("terms")
        rows = self._row_index(f)
        trial = self.p.copy()
        i = self.i_d[f]

        def u_dot(d):
            trial[i:i + 2] = d
            return np.asarray(terms.call({"x": x, "p": trial})["u_dot"]).ravel()[rows]

        a = u_dot((0.0, 0.0))
        y = self._y(x, trial)
        mf = self.p[self.i_mu_k[f]] * float(self._get(y, f"f_law_{f}")[0])
        if not np.linalg.norm(a) > 0:
            return None
        if not mf > 0:
            return a / np.linalg.norm(a)
        S = np.column_stack([(a - u_dot(e)) / mf for e in ((1.0, 0.0), (0.0, 1.0))])
        S = (S + S.T) / 2

        def size(c):
            return float(np.linalg.norm(np.linalg.solve(c * np.eye(2) + mf * S, a)))

        lo, hi = 0.0, float(np.linalg.norm(a)) + 1e-300
        if not size(lo) > 1.0:
            return None          # the cone holds after all: keep the static force's direction
        while size(hi) > 1.0:
            hi *= 2.0
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if size(mid) > 1.0 else (lo, mid)
        d = np.linalg.solve(hi * np.eye(2) + mf * S, a)
        return d / np.linalg.norm(d)

    def _row_index(self, f: str) -> list[int]:
        return rows_of(self.model, f)

    def _try_stick(self, t: float, x: np.ndarray, f: str, kind: str) -> bool:
        """Stick if the static cone holds the force then needed; else slip along it."""
        trial = self.p.copy()
        trial[self.i_mode[f]] = STICK
        y = self._y(x, trial)
        lam, limit = self._cone(y, f)
        if np.linalg.norm(lam) <= limit:
            self._set(t, f, STICK, None, kind)
            return True
        self._set(t, f, SLIP, lam, kind)
        return False

    def settle(self, t: float, x: np.ndarray, kind: str = "cone",
               started: list[str] | None = None) -> None:
        """Release the sticking contact whose cone is most violated until every cone holds;
        then align the slip directions of the contacts that started slipping (`started` and
        those released here)."""
        started = list(started or [])
        for _ in range(len(self.i_mode) + 1):
            y = self._y(x)
            worst, excess = None, 0.0
            for f, m in self.modes().items():
                if m != STICK:
                    continue
                lam, limit = self._cone(y, f)
                e = float(np.linalg.norm(lam)) - limit
                if e > excess:
                    worst, excess = f, e
            if worst is None:
                break
            self._set(t, worst, SLIP, y[self.rows[worst]], kind)
            self._hold(worst, True)
            started.append(worst)
        if started:
            self.align(x, started)

    def start(self, x: np.ndarray) -> None:
        """The modes at t = 0: separated where the normal force law is not positive, stick
        where the cone holds, slip elsewhere."""
        y = self._y(x)
        for f in self.i_mode:
            if not float(self._get(y, f"f_law_{f}")[0]) > 0:
                self._set(0.0, f, SEPARATED, None, "initial")
        self.settle(0.0, x, "initial")

    def on_event(self, t: float, x: np.ndarray, check: dict) -> str | None:
        """Apply the guard event `check` (a manifest validity record) at (t, x); returns a
        message when the switching chatters (the run must stop), else None."""
        f, kind = check["finger"], check["kind"]
        y = self._y(x)
        u = self._get(y, f"slip_velocity_{f}")
        if kind in ("slip_align", "slip_hold"):      # the friction direction, not the mode
            self._hold(f, kind == "slip_hold", u)
            self.refreshes += 1
            self.turns.append(t)
            if len(self.turns) == TURN_COUNT and t - self.turns[0] < CHATTER_WINDOW:
                return (f"slip direction switching without end: {TURN_COUNT} changes within "
                        f"{t - self.turns[0]:.3g} s up to t = {t:.9g} s ({f})")
            return None
        from_rest = []            # contacts that start slipping with u = 0
        if kind == "stick_slip":
            self._set(t, f, SLIP, y[self.rows[f]], kind)
            self._hold(f, True)
            from_rest.append(f)
        elif kind == "separation":
            self._set(t, f, SEPARATED, None, kind)
        elif np.linalg.norm(u) < self.hold_speed:      # slip_stop, or touching again slowly
            if self._try_stick(t, x, f, kind):
                self._stick_velocity(x)
            else:
                self._hold(f, True)
                from_rest.append(f)
        else:                     # touching again while sliding
            self._set(t, f, SLIP, u, kind)
            self._hold(f, False)
        self.settle(t, x, started=from_rest)
        self.recent.append((t, f))
        if len(self.recent) == CHATTER_COUNT and t - self.recent[0][0] < CHATTER_WINDOW:
            where = sorted({g for _, g in self.recent})
            return (f"contact modes chattering: {CHATTER_COUNT} switches within "
                    f"{t - self.recent[0][0]:.3g} s up to t = {t:.9g} s ({', '.join(where)})")
        return None

    def _stick_velocity(self, x: np.ndarray) -> None:
        """Remove the relative velocity a contact that just stuck still has (below
        HOLD_SPEED): the nearest velocity in the kinetic-energy metric with A v = 0 on every
        sticking row (docs/model.md §9's projection). Like a perfectly inelastic contact it
        never adds energy; the kinetic energy it removes is added to ∫dissipation, so the
        certificate's balance holds across it."""
        modes = self.modes()
        labels = self.model.manifest["constraints"]
        keep = [k for k, lab in enumerate(labels) if modes[lab.rsplit("_", 1)[1]] == STICK]
        iv = tf_state.velocity_indices(self.model)
        kin = self.model.kinematics(x, self.p)
        M = tf_state.mass_matrix(self.model, kin, self.params)
        v = x[iv]
        v_new = tf_state.project_velocity(M, kin["A"][keep], v)
        lost = 0.5 * (v @ M @ v - v_new @ M @ v_new)
        x[iv] = v_new
        x[self.model.state["dissipated"].offset] += lost
        self.kinetic_loss += lost

    def _hold(self, f: str, held: bool, u: np.ndarray | None = None) -> None:
        """Hold finger f's friction direction (at u/|u| if u is given) or align it with u."""
        self.p[self.i_align[f]] = 0.0 if held else 1.0
        if held and u is not None and np.linalg.norm(u) > 0:
            self.p[self.i_d[f]:self.i_d[f] + 2] = u / np.linalg.norm(u)

    def summary(self, t_end: float) -> dict:
        """transitions, mode_time (seconds per finger and mode) and the final modes."""
        times = {f: dict.fromkeys(MODE_NAMES, 0.0) for f in self.i_mode}
        current = dict.fromkeys(self.i_mode, MODE_NAMES[STICK])   # packed: all sticking
        since = dict.fromkeys(self.i_mode, 0.0)
        for tr in self.transitions:
            f = tr["finger"]
            times[f][current[f]] += tr["t"] - since[f]
            since[f], current[f] = tr["t"], tr["to"]
        for f in self.i_mode:
            times[f][current[f]] += t_end - since[f]
        return {"transitions": list(self.transitions), "mode_time": times,
                "final_modes": dict(current), "direction_changes": self.refreshes,
                "stick_kinetic_loss": self.kinetic_loss}
