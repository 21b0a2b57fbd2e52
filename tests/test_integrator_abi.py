"""The integrator's call interface is declared once (tripfinger/compiled/csrc/tf_integrator.h) and
mirrored by tripfinger.compiled.integrator_abi: every struct's fields agree with the header by
name, type and order, and by offset and size as the C compiler lays them out; the return codes
agree by name and value, and each stands for a run status."""
from __future__ import annotations

import ctypes
import re
import subprocess
from pathlib import Path

import pytest

from tripfinger.compiled import build, integrator_abi as abi
from tripfinger.compiled import model as tf_model

HEADER = tf_model.INTEGRATOR_C.parent / abi.HEADER
# the header's C field types and the ctypes type each must be mirrored by
SCALARS = {"double": ctypes.c_double, "long": ctypes.c_long, "int": ctypes.c_int}


def header_structs() -> dict[str, list[tuple[str, str]]]:
    """{struct name: [(C type, field name), ...]} read from the header's typedefs."""
    text = re.sub(r"/\*.*?\*/", "", HEADER.read_text(), flags=re.S)
    out = {}
    for name, body, alias in re.findall(r"typedef struct (\w+) \{(.*?)\} (\w+);", text, re.S):
        assert name == alias
        fields = []
        for decl in filter(None, (d.strip() for d in body.split(";"))):
            ctype, _, rest = decl.rpartition(" ")
            for part in rest.split(","):
                stars = len(part) - len(part.lstrip("*"))
                fields.append((ctype.replace("const ", "").strip() + "*" * stars,
                               part.lstrip("*")))
        out[name] = fields
    return out


def expected_ctype(ctype: str):
    base = ctype.rstrip("*")
    t = SCALARS.get(base) or abi.STRUCTS[base]
    for _ in range(len(ctype) - len(base)):
        t = ctypes.POINTER(t)
    return t


def test_header_declares_the_mirrored_structs():
    assert set(header_structs()) == set(abi.STRUCTS)


@pytest.mark.parametrize("name", sorted(abi.STRUCTS))
def test_fields_agree_by_name_type_and_order(name):
    fields = header_structs()[name]
    mirror = abi.STRUCTS[name]._fields_
    assert [f for _, f in fields] == [f for f, _ in mirror]
    for (ctype, field), (_, mtype) in zip(fields, mirror):
        assert mtype == expected_ctype(ctype), f"{name}.{field}: {ctype} vs {mtype}"


def test_offsets_and_sizes_agree_with_the_compiler(tmp_path):
    """The C compiler's offsetof and sizeof of every field and struct equal ctypes'."""
    structs = header_structs()
    lines = ['#include <stdio.h>', '#include <stddef.h>', f'#include "{HEADER}"',
             "int main(void) {"]
    for name, fields in structs.items():
        lines.append(f'  printf("{name} %zu\\n", sizeof({name}));')
        for _, f in fields:
            lines.append(f'  printf("{name}.{f} %zu\\n", offsetof({name}, {f}));')
    lines += ["  return 0;", "}"]
    src, exe = tmp_path / "layout.c", tmp_path / "layout"
    src.write_text("\n".join(lines) + "\n")
    subprocess.run([build.compiler(), str(src), "-o", str(exe)], check=True)
    got = dict(ln.split() for ln in subprocess.run([str(exe)], capture_output=True, text=True,
                                                   check=True).stdout.splitlines())
    for name, cls in abi.STRUCTS.items():
        assert int(got[name]) == ctypes.sizeof(cls), name
        for f, _ in cls._fields_:
            assert int(got[f"{name}.{f}"]) == getattr(cls, f).offset, f"{name}.{f}"


def test_cancelled_batch_runs_nothing(model3):
    """With the cancel flag set before the call, every run comes back TF_CANCELLED with no
    chunk made and the done counter counts every run."""
    from tripfinger.run.batch import _Record
    from tripfinger.config.params import table1
    from tripfinger.run.simulate import prepare
    runs = [prepare(table1(), 0.01) for _ in range(3)]
    records = [_Record(r) for r in runs]
    arr = (abi.Run * 3)(*[r.rec for r in records])
    cancel, done = ctypes.c_int(1), ctypes.c_int(0)
    assert model3.integrate_batch(arr, 3, 2, ctypes.byref(cancel), ctypes.byref(done)) == 0
    assert done.value == 3
    assert [(r.code, r.n_chunks, r.samples.n) for r in arr] == [(abi.TF_CANCELLED, 0, 0)] * 3


def test_the_library_a_run_compiles_is_lean(model3):
    """The library every run compiles has the runtime's functions and no test-only code (no
    `terms`, no timing loop); `terms` comes from its own library, built when first asked for."""
    lib = model3._c
    for name in ("rhs", "outputs", "validity", "kinematics", "grasp", "tf_integrate",
                 "tf_integrate_batch", "tf_rhs", "tf_sizes"):
        assert hasattr(lib, name), name
    for name in ("terms", "tf_rhs_loop", "tf_integrate_dop853"):
        assert not hasattr(lib, name), name
    assert model3.terms_library() != model3.library
    assert hasattr(ctypes.CDLL(str(model3.terms_library())), "terms")


def test_return_codes_mirror_the_header():
    """tf_integrator.h defines exactly C_STATUSES's codes (and TF_CANCELLED), integrator.c
    defines none of its own, no model folder carries a status header any more, and each code
    stands for a run status, "event" or "caller_error"."""
    from tripfinger.run.statuses import Status
    text = re.sub(r"/\*.*?\*/", "", HEADER.read_text(), flags=re.S)
    defined = {n: int(c) for n, c in re.findall(r"#define (TF_\w+)\s+\(?(-?\d+)\)?", text)}
    assert defined == {**abi.CODES, "TF_CANCELLED": abi.TF_CANCELLED}
    assert len(set(defined.values())) == len(defined)
    csrc = (tf_model.INTEGRATOR_C).read_text()
    assert not re.search(r"#define TF_[A-Z_]+\s+-?\(?\d", csrc)
    assert not list(tf_model.generated_dir().rglob("tf_status.h"))
    for e in abi.C_STATUSES:
        assert e["status"] in ("event", "caller_error") or Status(e["status"])
