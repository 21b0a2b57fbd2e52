"""A non-editable install carries generated/ (C sources and the serialized rhs) and works."""
from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_wheel_contains_generated_and_runs(tmp_path):
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                    "-q", "-w", str(wheels), str(ROOT)], check=True, capture_output=True)
    (whl,) = wheels.glob("tripfinger-*.whl")
    names = set(zipfile.ZipFile(whl).namelist())
    for model in ("three_finger", "two_finger", "three_finger_polyhedron"):
        for f in ("model.c", "model.h", "rhs.casadi", "manifest.json", "table1.toml",
                  "terms.c", "terms.h", "outputs.c", "outputs.h"):
            assert f"tripfinger/_generated/{model}/{f}" in names
            assert f"tripfinger/_generated/{model}/coulomb/{f}" in names   # contact.model
    assert {"tripfinger/compiled/csrc/integrator.c",
            "tripfinger/compiled/csrc/tf_integrator.h"} <= names   # the return codes too
    for f in ("model.c", "model.h", "outputs.c", "terms.c", "rhs.casadi", "manifest.json",
              "table1.toml"):
        assert f"tripfinger/_generated/three_finger_surface/{f}" in names   # no coulomb/
    assert not [n for n in names if n.endswith("tf_status.h")]   # the runtime's, not a model's
    for model in ("three_finger", "two_finger", "three_finger_polyhedron"):
        assert f"tripfinger/hands/{model}.toml" in names
    assert "tripfinger/_derive/codegen.py" in names and "tripfinger/commands/derive_command.py" in names
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target",
                    str(site), str(whl)], check=True, capture_output=True)
    code = ("import tripfinger.compiled.model as m; from tripfinger.run.simulate import simulate; "
            "from tripfinger.config import params; print(m.generated_dir()); "
            "r = simulate(params.from_dict({'fingers': 2}), t_end=0.05); print(r.status); "
            "from tripfinger.analysis.jacobians import derivatives; "
            "print(derivatives('two_finger').jac_x(r.x[-1], params.pack(r.params, "
            "r.model.manifest)).shape)")
    env = dict(os.environ, PYTHONPATH=str(site), TRIPFINGER_CACHE=str(tmp_path / "cache"))
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, check=True,
                         capture_output=True, text=True).stdout.split()
    assert out[0].startswith(str(site)) and out[0].endswith("_generated")
    assert out[1] == "success"
    assert out[2] == "(32,"  # the two-finger state Jacobian from the installed rhs.casadi
    # the wheel's derive/ (tripfinger._derive) finds the wheel's hands/
    code = ("from tripfinger.commands.derive_command import derive_package; d = derive_package(); "
            "import importlib; h = importlib.import_module(d.__name__ + '.hand'); "
            "print(d.__name__, sorted(h.shipped_hands()))")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, check=True,
                         capture_output=True, text=True).stdout
    assert out.split()[0] == "tripfinger._derive" and "'three_finger'" in out
    # without SymPy, `tripfinger derive` says how to install it and exits 3 (environment)
    code = ("import sys; sys.modules['sympy'] = None; from tripfinger.commands.cli import main; "
            f"sys.exit(main(['derive', '--hand', {str(ROOT / 'hands' / 'two_finger.toml')!r}, "
            f"'--out', {str(tmp_path / 'm')!r}]))")
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env,
                          capture_output=True, text=True)
    assert proc.returncode == 3, proc.stderr
    assert "needs SymPy" in proc.stderr and "tripfinger[derive]" in proc.stderr
    assert not (tmp_path / "m").exists()
