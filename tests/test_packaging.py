"""A non-editable install carries generated/ and works; the state Jacobian is compiled on demand."""
from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np

from conftest import random_params, random_state

ROOT = Path(__file__).resolve().parents[1]


def test_wheel_contains_generated_and_runs(tmp_path):
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                    "-q", "-w", str(wheels), str(ROOT)], check=True, capture_output=True)
    (whl,) = wheels.glob("tripfinger-*.whl")
    names = set(zipfile.ZipFile(whl).namelist())
    for model in ("three_finger", "two_finger", "three_finger_polyhedron"):
        for f in ("model.c", "model.h", "rhs_jac.c", "manifest.json", "table1.toml"):
            assert f"tripfinger/_generated/{model}/{f}" in names
    assert "tripfinger/csrc/integrator.c" in names
    for model in ("three_finger", "two_finger", "three_finger_polyhedron"):
        assert f"tripfinger/_generated/{model}/tf_status.h" in names
        assert f"tripfinger/hands/{model}.toml" in names
    assert "tripfinger/_derive/codegen.py" in names and "tripfinger/derive_command.py" in names
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target",
                    str(site), str(whl)], check=True, capture_output=True)
    code = ("import tripfinger.model as m; from tripfinger.simulate import simulate; "
            "from tripfinger import params; print(m.generated_dir()); "
            "r = simulate(params.from_dict({'fingers': 2}), t_end=0.05); print(r.status)")
    env = dict(os.environ, PYTHONPATH=str(site), TRIPFINGER_CACHE=str(tmp_path / "cache"))
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, check=True,
                         capture_output=True, text=True).stdout.split()
    assert out[0].startswith(str(site)) and out[0].endswith("_generated")
    assert out[1] == "success"
    # the wheel's derive/ (tripfinger._derive) finds the wheel's hands/
    code = ("from tripfinger.derive_command import derive_package; d = derive_package(); "
            "import importlib; h = importlib.import_module(d.__name__ + '.hand'); "
            "print(d.__name__, sorted(h.shipped_hands()))")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, check=True,
                         capture_output=True, text=True).stdout
    assert out.split()[0] == "tripfinger._derive" and "'three_finger'" in out
    # without SymPy, `tripfinger derive` says how to install it and exits 3 (environment)
    code = ("import sys; sys.modules['sympy'] = None; from tripfinger.cli import main; "
            f"sys.exit(main(['derive', '--hand', {str(ROOT / 'hands' / 'two_finger.toml')!r}, "
            f"'--out', {str(tmp_path / 'm')!r}]))")
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env,
                          capture_output=True, text=True)
    assert proc.returncode == 3, proc.stderr
    assert "needs SymPy" in proc.stderr and "tripfinger[derive]" in proc.stderr
    assert not (tmp_path / "m").exists()


def test_state_jacobian_matches_finite_differences(model3):
    rng = np.random.default_rng(2)
    prm = random_params(rng)
    x, p = random_state(model3, prm, rng)
    J = np.asarray(model3.function("rhs_jac")(x, p))
    h = 1e-7 * np.maximum(np.abs(x), 1e-2)
    fd = np.empty_like(J)
    for k in range(len(x)):
        e = np.zeros_like(x)
        e[k] = h[k]
        fd[:, k] = (model3.c_rhs(x + e, p) - model3.c_rhs(x - e, p)) / (2 * h[k])
    # central differences with relative steps 1e-7: truncation ~1e-14·|f'''|, rounding
    # ~eps·|f|/h ~ 1e-9·|f|; compared relative to each column's scale.
    scale = np.maximum(np.abs(J).max(axis=0), 1e-300)
    assert (np.abs(J - fd).max(axis=0) / scale).max() < 1e-4
