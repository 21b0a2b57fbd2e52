# ---
# jupyter:
#   jupytext:
#     formats: py:percent
# ---

# %% [markdown]
# # tripfinger in twenty minutes
#
# From the paper's simulation (Table I) to a hand of your own and a map of where its grasp is
# stable. Run it as a script from the repository's root (`.venv/bin/python
# examples/tutorial.py`), or open it as a notebook with jupytext (`jupytext --to notebook
# examples/tutorial.py`). Everything it writes goes to `results/tutorial/` (or the folder in
# `$TUTORIAL_OUT`). The derivation in step 4 needs the `derive` extra (SymPy), which
# `make test` installs; it takes about a minute.

# %%
import os
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import tripfinger
from tripfinger.commands import cli
from tripfinger.storage import results
from tripfinger import simulate
from tripfinger.analysis import stability
from tripfinger import sweep, table1

OUT = Path(os.environ.get("TUTORIAL_OUT", "results/tutorial"))
OUT.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## 1. The paper's run
#
# `table1()` is the paper's Table I as parameters; `simulate` runs the closed loop — the
# controller (34) with the adaptive law (33) on the derived equations of motion — and checks
# the energy certificate (45) at every output sample.

# %%
run = simulate(table1(), t_end=3.0)
print(run.status, "| certificate passed:", run.certificate.passed,
      "| balance residual:", f"{run.certificate.balance_residual:.2g}")
print("final normal forces [N]:", {f: round(float(run[f"f_{f}"][-1]), 4)
                                   for f in run.model.fingers})

# %% [markdown]
# ## 2. One parameter changed, no re-derivation
#
# Every number of Table I is a run-time parameter. A stiffer virtual spring (the grasping
# force f_d) settles faster; |v| (the norm of every velocity) tells when the motion is over.

# %%
stiff = simulate(table1().with_values(**{"control.f_d": 1.5}), t_end=3.0)

fig = Figure(figsize=(6, 3.5), layout="constrained")
FigureCanvasAgg(fig)
ax = fig.subplots()
for r, label in ((run, "Table I (f_d = 0.5 N)"), (stiff, "f_d = 1.5 N")):
    ax.semilogy(r.t, r.speed, label=label)
ax.set(xlabel="t [s]", ylabel="|v| (rad/s and m/s in one norm)", title="settling")
ax.legend()
fig.savefig(OUT / "settling.png", dpi=100)
print("wrote", OUT / "settling.png")

# %% [markdown]
# ## 3. A result folder, and why the grasp is stable
#
# `results.write` stores a run as `trajectory.h5` and `summary.json`; `stability` linearises
# the closed loop at its last sample and counts the zero eigenvalues of the equilibrium
# manifold against their predicted number.

# %%
folder = OUT / "table1"
results.write(simulate(table1(), t_end=8.0), folder, plots=False, overwrite=folder.exists())
spec = stability.stability(folder)
print(f"at t = {spec['time']:g} s: at rest {spec['at_rest']}, {spec['n_zero']} zero eigenvalues"
      f" ({spec['n_zero_predicted']} predicted), slowest decay rate "
      f"{spec['slowest_decay_rate']:.3g} 1/s")

# %% [markdown]
# ## 4. A hand of your own
#
# A hand is a TOML file. `examples/hands/four_finger.toml` adds a fourth finger on the box's
# far face; `tripfinger derive` builds its kinematics, energies, constraints and equations
# from first principles and writes a model folder that `simulate` loads like a shipped model.

# %%
model_dir = OUT / "four_finger"
args = ["-q", "derive", "--hand", "examples/hands/four_finger.toml", "--out", str(model_dir)]
assert cli.main(args + (["--overwrite"] if model_dir.exists() else [])) == 0
four = simulate(tripfinger.from_dict({"model": {"name": str(model_dir)}}), t_end=2.0)
print(four.model.fingers, four.status, "| certificate passed:", four.certificate.passed)

# %% [markdown]
# ## 5. Where is the grasp stable?
#
# A sweep varies parameters or the initial state over a grid and classifies every run. Here:
# the object pushed sideways and up at the start, with two fingers and with three (the
# shipped `examples/push.toml`, shortened to a 3 × 3 grid of 3 s runs).

# %%
sw = sweep.load_sweep("examples/push.toml", {"t_end": 3.0,
                                              "axes.object.xd0[0].num": 3,
                                              "axes.object.xd0[2].num": 3})
table = sweep.run_serial(sw)          # in this process, one run after another
(OUT / "sweep").mkdir(exist_ok=True)
maps = sweep.write_maps(table, sw, OUT / "sweep")
print(table.groupby("fingers")["class"].value_counts().unstack(fill_value=0))
print("maps:", [p.name for p in maps])

# %% [markdown]
# `sweep.run(sw, out, workers=N)` runs the same on Dask worker processes (or a cluster) and
# writes a resumable sweep folder, as `tripfinger sweep` does. Worker processes import the
# main script, so call it from a script under `if __name__ == "__main__":`.

# %% [markdown]
# Next: docs/api.md for the whole API, docs/hands.md for hand files, docs/README-sweep.md for
# sweep files and what the push map says about two fingers against three.
