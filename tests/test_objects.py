"""Polyhedral objects (docs/README-objects.md): the three_finger_polyhedron model,
whose faces are run-time parameters, against the box model and against kinematics written
here; the examples' grasps by IK; the polyhedron's mass properties against textbook formulas;
bad polyhedra refused with one line."""
from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import numpy as np
import pytest

from conftest import random_params, random_state
from docsgen.compare import assert_matches, stored
from docsgen.output import load_script
from tripfinger.commands import cli
from tripfinger.config import face_params, ik, polyhedron
from tripfinger.config import params as tp
from tripfinger.base.errors import ConfigError
from tripfinger.compiled.model import load
from tripfinger.run.simulate import simulate
from tripfinger.config.state import R_from_quat, config_state, velocity_indices

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples" / "objects"
POLY = "three_finger_polyhedron"
# docs/numbers/objects.json: what `python -m docsgen --only objects` measured for the docs
DOCS = stored("objects")


def example(name: str) -> dict:
    return tomllib.loads((EXAMPLES / f"{name}.toml").read_text())


def example_params(name: str, **overrides) -> tp.Params:
    return tp.from_dict(example(name), overrides)


@pytest.fixture(scope="module")
def poly():
    return load(POLY)


def _g(model, y, name):
    return y[model.outputs[name].slice]


def face_frame(P: tp.Params, f: str, R: np.ndarray):
    """World outward normal and tangents of finger f's face, from its face_* parameters."""
    fp = P.finger(f)
    return R @ np.array(fp.face_normal), (R @ np.array(fp.face_u), R @ np.array(fp.face_v))


# --- the box is a special case ------------------------------------------------------------

def _box_twin(P3: tp.Params) -> tp.Params:
    """P3 (a three_finger configuration) on the polyhedral model with box.toml's faces."""
    box = example("box")["object"]
    return tp.on_model(P3, POLY, {"faces": box["faces"], "contacts": box["contacts"]})


def test_box_rhs_equals_three_finger(poly, model3):
    """At 20 random states and random parameters the polyhedral model with Table I's box
    gives the box model's right-hand side, outputs and validity signs to 1e-12 relative (the
    same expressions up to multiplications by exact 0 and ±1: rounding only)."""
    rng = np.random.default_rng(15)
    worst = 0.0
    for _ in range(20):
        P3 = random_params(rng)
        Pp = _box_twin(P3)
        x, p3 = random_state(model3, P3, rng, consistent=False)
        pp = tp.pack(Pp, poly.manifest)
        a, b = model3.c_rhs(x, p3), poly.c_rhs(x, pp)
        assert np.abs(a - b).max() <= 1e-12 * np.abs(a).max()
        worst = max(worst, float(np.abs(a - b).max() / np.abs(a).max()))
        ya, yb = model3.outputs_of(x, p3), poly.outputs_of(x, pp)
        for name in ("E", "dE_dt", "f_index", "f_middle", "f_thumb", "Delta_N_thumb",
                     "Delta_f_middle", "object_torque"):
            va, vb = _g(model3, ya, name), _g(poly, yb, name)
            assert np.abs(va - vb).max() <= 1e-12 * max(np.abs(va).max(), 1e-300), name
        for f, (ta, tb) in {"index": ("Y", "u"), "middle": ("X", "u"), "thumb": ("Z", "v")}.items():
            assert abs(_g(model3, ya, f"{ta}_{f}")[0] - _g(poly, yb, f"{tb}_{f}")[0]) <= 1e-15
    # docs/README-objects.md's "max relative difference" (wedge_sweep.box_check, the same
    # seed and states): pure rounding, equal bit for bit with the same compiled C. Another
    # build (no FMA contraction: TRIPFINGER_PORTABLE, another compiler) rounds each operation
    # differently, so only the decade of a rounding-level number reproduces (ROUNDING_DECADE;
    # the doc shows its order of magnitude; the requirement is the 1e-12 above): its stored
    # tolerance (docsgen/sources/objects.py TOLERANCE) is that decade
    assert_matches("objects", {"box_rhs_rel": worst})


def test_box_config_is_table1():
    P = example_params("box")
    T = tp.table1()
    assert P.model == POLY and P.object.I == T.object.I and P.object.m == T.object.m
    assert all(P.finger(f.name).q0 == f.q0 for f in T.hand)
    np.testing.assert_array_equal(P.finger("index").face_normal, [1, 0, 0])
    assert P.finger("thumb").face_offset == T.object.shape.W_t


def test_box_5s_final_state_equals_table1():
    """examples/objects/box.toml for 5 s ends where Table I's run ends, to 1e-9 in every state
    entry (SI): the same right-hand side to rounding (above), integrated with the same steps."""
    a = simulate(tp.table1(), t_end=5.0)
    b = simulate(example_params("box"), t_end=5.0)
    assert a.status == b.status == "success"
    diff = np.abs(a.x[-1] - b.x[-1]).max()
    assert diff <= 1e-9
    # docs/README-objects.md's figures (wedge_sweep.box_check): the same runs give the same
    # steps and the same rounding-level difference (as above, its decade). Step counts: an
    # accept/reject decision near the controller's threshold flips with the last bits of the
    # error estimate, and the step sequence after it differs: the box and its polyhedral copy
    # (right-hand sides equal to 1e-14) take 8183 and 8189 steps on the machine that wrote the
    # JSON; the portable build (no FMA, baseline NumPy kernels) took 8176 and 8138, 0.6 % off.
    # A count scales as tol^(-1/8), so 2 % is what a factor 1.2 in the effective tolerance
    # would give: room for rounding, far below a change of method or order (tens of %); the
    # tolerances are objects.json's (docsgen/sources/objects.py TOLERANCE)
    assert_matches("objects", {"box_state_abs": diff, "box_steps_table1": a.stats["steps"],
                               "box_steps": b.stats["steps"]})


# --- generic physics on a polyhedral object -----------------------------------------------

@pytest.fixture(scope="module")
def wedge_run():
    return simulate(example_params("wedge"), t_end=5.0)


@pytest.fixture(scope="module")
def hex_run():
    return simulate(example_params("hexagonal_prism"), t_end=5.0)


def _random_wedge(rng):
    P = random_params(rng)
    return _on_shape(P, "wedge", rng)


def _on_shape(P3: tp.Params, name: str, rng) -> tp.Params:
    """P3's random hand, control and gravity on the polyhedral model with example `name`'s
    object (a random wedge angle for the wedge), its grasp from IK."""
    d = P3.to_dict()
    for k in ("D_i", "d", "W_m", "W_t", "h", "I"):
        d["object"].pop(k)
    ex = example(name)
    d["object"].update({k: v for k, v in ex["object"].items() if k != "m"})
    if name == "wedge":
        d["object"]["wedge"]["angle"] = float(rng.uniform(0, 40))
    d["model"]["name"] = POLY
    d["grasp"] = ex["grasp"]
    for f in ("index", "middle", "thumb"):
        d[f]["q0"] = tp.table1().finger(f).q0
    return tp.from_dict(d)


def test_energy_identity_on_the_wedge(poly):
    """dE/dt = −dissipation at 20 random consistent states of random wedges (rel 1e-9, as for
    the box model: the identity is exact, only rounding remains)."""
    rng = np.random.default_rng(151)
    for _ in range(20):
        P = _random_wedge(rng)
        x, p = random_state(poly, P, rng, consistent=True)
        y = poly.outputs_of(x, p)
        dE, D = float(_g(poly, y, "dE_dt")[0]), float(_g(poly, y, "dissipation")[0])
        assert D > 0 and abs(dE + D) <= 1e-9 * D


def test_rows_mean_no_slip_on_the_wedge(poly):
    """A·v equals the tangential velocity (along the face's R t_u, R t_v) of the fingertip's
    material point at the contact centre minus the object's, by rigid-body kinematics."""
    rng = np.random.default_rng(152)
    for _ in range(10):
        P = _random_wedge(rng)
        x, p = random_state(poly, P, rng, consistent=False)
        kin, y = poly.kinematics(x, p), poly.outputs_of(x, p)
        R = R_from_quat(x[poly.state["object.quat"].slice])
        xo, xd = x[poly.state["object.x"].slice], x[poly.state["object.xd"].slice]
        om = R @ x[poly.state["object.w"].slice]
        slips = []
        for f in poly.fingers:
            n, ts = face_frame(P, f, R)
            qd = x[poly.state[f"{f}.qd"].slice]
            x0 = kin[f"x0_{f}"].ravel()
            c = x0 - (P.finger(f).r - _g(poly, y, f"delta_r_{f}")[0]) * n
            slip = (kin[f"J0_{f}"] @ qd + np.cross(kin[f"JOmega_{f}"] @ qd, c - x0)) \
                - (xd + np.cross(om, c - xo))
            slips += [t @ slip for t in ts]
        v = x[velocity_indices(poly)]
        Av = kin["A"] @ v
        assert np.abs(Av - slips).max() <= 1e-12 * np.abs(v).max()


def test_contact_coordinates_and_rows_against_finite_differences(poly):
    """(6) and (11) on the tilted faces against their definitions (Δr = r + c + (R n)·(x − x_0),
    u = (R t_u)·(x_0 − x)); and each row = du/dt − (r − Δr)(R t_u)·(−Ṙn + Ω × Rn), with du/dt
    by central differences of the output along the flow (error ~h²: 1e-7 relative)."""
    rng = np.random.default_rng(153)
    iv = velocity_indices(poly)
    for _ in range(5):
        P = _random_wedge(rng)
        x, p = random_state(poly, P, rng, consistent=False)
        kin, y = poly.kinematics(x, p), poly.outputs_of(x, p)
        R = R_from_quat(x[poly.state["object.quat"].slice])
        xo = x[poly.state["object.x"].slice]
        xdot = poly.c_rhs(x, p)
        h = 1e-6

        def coord(s, name):
            xs = x + s * xdot
            xs[iv] = x[iv]
            return _g(poly, poly.outputs_of(xs, p), name)[0]

        w_world = R @ x[poly.state["object.w"].slice]
        for j, f in enumerate(poly.fingers):
            fp = P.finger(f)
            n, ts = face_frame(P, f, R)
            x0 = kin[f"x0_{f}"].ravel()
            dr = fp.r + fp.face_offset + n @ (xo - x0)
            assert abs(dr - _g(poly, y, f"delta_r_{f}")[0]) <= 1e-15
            Omega = kin[f"JOmega_{f}"] @ x[poly.state[f"{f}.qd"].slice]
            rolling = -np.cross(w_world, n) + np.cross(Omega, n)
            for k, (t, a) in enumerate(zip(ts, "uv")):
                assert abs(t @ (x0 - xo) - _g(poly, y, f"{a}_{f}")[0]) <= 1e-15
                rate = (coord(h, f"{a}_{f}") - coord(-h, f"{a}_{f}")) / (2 * h)
                row = rate - (fp.r - dr) * t @ rolling
                Av = float(_g(poly, y, f"Av_{a}_{f}")[0])
                assert abs(row - Av) <= 1e-7 * np.abs(x[iv]).max(), (f, a)


@pytest.mark.parametrize("name", ["wedge", "hexagonal_prism"])
def test_examples_converge_with_their_certificates(name, wedge_run, hex_run):
    r = wedge_run if name == "wedge" else hex_run
    assert r.status == "success", r.message
    assert r.certificate.passed and r.certificate.balance_residual <= 1e-6
    # force balance on the object at rest: the net contact force and torque vanish
    assert np.abs(r["object_force"][-1]).max() <= 1e-3 * max(r[f"f_{f}"][-1] for f in
                                                              ("index", "middle", "thumb"))


def test_wedge_contacts_stay_on_the_tilted_faces(wedge_run, poly):
    """Along the run, each contact centre c = x_0 − (r − Δr) R n lies on its face's plane
    (n·(Rᵀ(c − x)) = c_face to 1e-12 m) inside its polygon (the validity margins)."""
    r, P = wedge_run, wedge_run.params
    p = tp.pack(P, poly.manifest)
    for i in range(0, len(r.t), 500):
        x = r.x[i]
        R = R_from_quat(x[poly.state["object.quat"].slice])
        kin = poly.kinematics(x, p)
        for f in poly.fingers:
            fp = P.finger(f)
            n, _ = face_frame(P, f, R)
            c = kin[f"x0_{f}"].ravel() - (fp.r - r[f"delta_r_{f}"][i]) * n
            local = R.T @ (c - x[poly.state["object.x"].slice])
            assert abs(np.array(fp.face_normal) @ local - fp.face_offset) <= 1e-12
            uv = np.array([np.array(fp.face_u) @ local, np.array(fp.face_v) @ local])
            margin = np.array(fp.face_c) - np.array(fp.face_a) * uv[0] - np.array(fp.face_b) * uv[1]
            assert margin.min() > 0


# --- IK on the examples' faces -------------------------------------------------------------

@pytest.mark.parametrize("name,finger,face,coords", [
    ("wedge", "index", "+X", [-0.006, 0.002]), ("wedge", "middle", "+Y", [-0.004, 0.005]),
    ("wedge", "thumb", "-Y", [-0.004, -0.001]),
    ("hexagonal_prism", "index", "side5", [0.001, 0.002]),
    ("hexagonal_prism", "index", "side0", [-0.001, 0.002]),
    ("hexagonal_prism", "middle", "side1", [-0.002, 0.005]),
    ("hexagonal_prism", "thumb", "side4", [-0.002, 0.0])])
def test_ik_on_each_contacted_face(poly, name, finger, face, coords):
    """IK puts the contact at the requested (u, v) and Δr on the face, by the compiled outputs."""
    d = example(name)
    d["object"]["contacts"] = {**d["object"]["contacts"], finger: face}
    d["grasp"][finger] = coords
    P = tp.from_dict(d)
    y = poly.outputs_of(config_state(poly, P), tp.pack(P, poly.manifest))
    got = [_g(poly, y, f"{a}_{finger}")[0] for a in "uv"]
    np.testing.assert_allclose(got, coords, rtol=0, atol=1e-12)
    i = ["index", "middle", "thumb"].index(finger)
    assert abs(_g(poly, y, f"delta_r_{finger}")[0] - d["grasp"]["delta_r"][i]) <= 1e-12


# --- mass properties, against textbook formulas ---------------------------------------------

def test_mass_properties_of_box_and_hexagonal_prism():
    box = polyhedron.faces_of(tp._raw_flatten(example("box"), {"object"}))
    mp = polyhedron.mass_properties(box, 0.05)
    D, W, h = 0.035, 0.02, 0.035
    assert abs(mp.volume - D * W * h) <= 1e-18
    np.testing.assert_allclose(np.diag(mp.inertia), np.diag(tp.box_inertia(0.05, D, W, h)),
                               rtol=1e-12)
    hexa = polyhedron.faces_of(tp._raw_flatten(example("hexagonal_prism"), {"object"}))
    mp = polyhedron.mass_properties(hexa, 0.05)
    s = 2 * 0.0125 / np.sqrt(3)
    assert abs(mp.volume - 3 * np.sqrt(3) / 2 * s**2 * 0.035) <= 1e-15
    # regular hexagonal prism: I_z = 5/12 m s², I_x = I_y = m (5 s²/24 + h²/12)
    np.testing.assert_allclose(np.diag(mp.inertia), [0.05 * (5 * s**2 / 24 + 0.035**2 / 12)] * 2
                               + [5 / 12 * 0.05 * s**2], rtol=1e-12)
    assert np.abs(mp.inertia - np.diag(np.diag(mp.inertia))).max() <= 1e-20
    # and a configuration without object.I gets it (not the model's default, Table I's box's)
    np.testing.assert_allclose(example_params("hexagonal_prism").object.I, mp.inertia,
                               rtol=0, atol=1e-20)
    assert "object.I of the uniform solid (no inertia given)" in \
        example_params("hexagonal_prism").notes


def test_wedge_centre_of_mass():
    """The trapezoidal prism's centroid: x̄ = Σ over its two triangles... here by the
    trapezoid formula x̄ = (D + d)/3 · (b₁ − b₂)/(b₁ + b₂)... measured from its mid-line."""
    faces = polyhedron.faces_of({"object.wedge": {"angle": 20.0, "D_i": 0.0175, "d": 0.0175,
                                                  "W": 0.01, "h": 0.035}})
    mp = polyhedron.mass_properties(faces, 0.05)
    t = np.tan(np.radians(10.0))
    b1, b2, L = 2 * (0.01 + 0.0175 * t), 2 * (0.01 - 0.0175 * t), 0.035   # widths at ±X
    xbar = L / 3 * (b1 + 2 * b2) / (b1 + b2)                              # from the +X side
    assert abs(mp.com[0] - (0.0175 - xbar)) <= 1e-15 and np.abs(mp.com[1:]).max() <= 1e-16


# --- bad polyhedra: one line, exit 2 -------------------------------------------------------

def _faces_with(edit) -> dict:
    d = copy.deepcopy(example("box"))
    edit(d["object"]["faces"])
    return d


def _set(i, key, value):
    def edit(faces):
        faces[i][key] = value
    return edit


BAD = [
    ("non-unit normal", _faces_with(_set(0, "normal", [1.1, 0.0, 0.0])), "not a unit vector"),
    ("tangents not orthonormal",
     _faces_with(_set(0, "tangents", [[0.0, 1.0, 0.0], [0.0, 0.6, 0.8]])), "not orthonormal"),
    ("non-convex polygon", _faces_with(_set(0, "polygon", [[-0.01, -0.0175], [0.0, 0.0],
                                                           [0.01, -0.0175], [0.01, 0.0175],
                                                           [-0.01, 0.0175]])), "not convex"),
    ("polygon does not close", _faces_with(_set(0, "polygon", [[-0.01, -0.0175],
                                                               [0.009, -0.0175], [0.01, 0.0175],
                                                               [-0.01, 0.0175]])),
     "does not close"),
    ("a face missing", _faces_with(lambda f: f.pop(5)), "does not close"),
    ("finger on a missing face", {**example("box"), "object": {
        **example("box")["object"], "contacts": {"index": "+Z"}}}, "no such face"),
]


@pytest.mark.parametrize("case", range(len(BAD)), ids=[b[0] for b in BAD])
def test_bad_polyhedra_refused(case):
    _, data, words = BAD[case]
    with pytest.raises(ConfigError) as exc:
        tp.from_dict(data)
    assert words in str(exc.value) and "\n" not in str(exc.value)


def test_non_convex_solid_refused():
    """An L-shaped prism (a non-convex cap) and a box with a valley in its top (every face a
    convex polygon, every edge shared: closed but not convex) are refused."""
    section = [[0, 0], [0.02, 0], [0.02, 0.01], [0.01, 0.01], [0.01, 0.02], [0, 0.02]]
    with pytest.raises(ConfigError, match="not convex"):
        polyhedron.faces_of({"object.prism": {"section": section, "h": 0.01}})
    L, W, h, dip = 0.01, 0.01, 0.01, 0.004
    P = np.array
    quads = []
    for s in (-1, 1):
        quads.append(((s, 0, 0), [(s * L, -W, -h), (s * L, 0, -h), (s * L, 0, h - dip),
                                  (s * L, -W, h)]))
        quads.append(((s, 0, 0), [(s * L, 0, -h), (s * L, W, -h), (s * L, W, h),
                                  (s * L, 0, h - dip)]))
        quads.append(((0, s, 0), [(-L, s * W, -h), (L, s * W, -h), (L, s * W, h),
                                  (-L, s * W, h)]))
        quads.append(((0, 0, -1), [(-L, 0, -h), (L, 0, -h), (L, s * W, -h), (-L, s * W, -h)]))
        n = P([0, -s * dip, W]) / np.hypot(dip, W)
        quads.append((n, [(-L, s * W, h), (L, s * W, h), (L, 0, h - dip), (-L, 0, h - dip)]))
    faces = [polyhedron.face_from_points(f"f{i}", P(n, float), P(pts, float))
             for i, (n, pts) in enumerate(quads)]
    with pytest.raises(ConfigError, match="not convex"):
        polyhedron.check_closed(faces)
    # without the valley (dip = 0 would make the top two coplanar faces): a valid solid
    polyhedron.check_closed(polyhedron.prism(P([[-L, -W], [L, -W], [L, W], [-L, W]]), 2 * h))


def test_bad_polyhedron_through_the_cli(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    text = (EXAMPLES / "box.toml").read_text().replace("normal = [1.0, 0.0, 0.0]",
                                                       "normal = [0.9, 0.0, 0.0]")
    (tmp_path / "bad.toml").write_text(text)
    assert cli.main(["simulate", "--config", "bad.toml", "--out", "r"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a unit vector" in err and "Traceback" not in err
    assert not (tmp_path / "r").exists()


def test_raw_face_parameters_checked():
    """Setting a face's parameters directly is checked against the manifest constraints."""
    with pytest.raises(ConfigError, match="unit vector"):
        tp.from_dict({"model": {"name": POLY}}, {"index.face_normal": [1.0, 0.1, 0.0]})
    with pytest.raises(ConfigError, match="not orthonormal"):
        tp.from_dict({"model": {"name": POLY}}, {"index.face_v": [0.0, 0.6, 0.8]})


def test_object_frame_at_the_centre_of_mass(poly):
    """The model's faces are the given ones moved to the uniform solid's centre of mass: every
    vertex is the given one minus the centre (wedge: 1.8 mm off the box's centre), and the
    moved solid's own centre of mass is its origin."""
    values = tp._raw_flatten(example("wedge"), {"object"})
    given = polyhedron.faces_of(values)
    res = face_params.resolve(values, poly.manifest, set(values))
    com = res.mass.com
    assert com[0] > 1e-3
    for a, b in zip(given, res.faces):
        np.testing.assert_allclose(b.points(), a.points() - com, rtol=0, atol=1e-16)
    np.testing.assert_allclose(polyhedron.mass_properties(res.faces, 0.05).com, 0, atol=1e-17)
    P = example_params("wedge")
    plus_x = next(f for f in res.faces if f.name == "+X")
    assert P.finger("index").face_offset == plus_x.offset
    assert abs(plus_x.offset - (0.0175 - com[0])) <= 1e-17


@pytest.mark.parametrize("name", ["wedge", "hexagonal_prism"])
def test_finger_equations_in_delta_D_terms_on_tilted_faces(name, wedge_run, hex_run, poly):
    """Each finger's equation of motion written in ΔD∞'s terms (derive/equilibrium.py on a
    polyhedral face: normal n, tangents t_u, t_v):

        −J_0ᵀ(R n) Δf + (rows_q)ᵀ Δλ + r Q ΔN + C q̇ + H q̈ + (Ḣ q̇ − ½∂_q q̇ᵀHq̇)
            − 2 η_j (R n)ᵀ(R w − Ω) J_Ωᵀ(R n) = 0,

    at the run's last state (q̈ from the right-hand side, H and the velocity terms from the
    compiled terms, the twist damping (22) typed here). At rest it is the static balance of
    docs/model.md §8; here it holds at any state, so to rounding: 1e-12 of the largest term."""
    r = wedge_run if name == "wedge" else hex_run
    P, x, y = r.params, r.x[-1], r.y[-1]
    p = tp.pack(P, poly.manifest)
    kin = poly.kinematics(x, p)
    terms = {k: np.asarray(v) for k, v in poly.function("terms").call({"x": x, "p": p}).items()}
    xdot = poly.c_rhs(x, p)
    R = R_from_quat(x[poly.state["object.quat"].slice])
    w = R @ x[poly.state["object.w"].slice]
    col = 0
    for j, f in enumerate(poly.fingers):
        n, fp = poly.dof[f], P.finger(f)
        n_out, _ = face_frame(P, f, R)
        qd, qdd = x[poly.state[f"{f}.qd"].slice], xdot[poly.state[f"{f}.qd"].slice]
        rows = kin["A"][2 * j:2 * j + 2, col:col + n]
        dl = np.array([_g(poly, y, f"Delta_lambda_{a}_{f}")[0] for a in "uv"])
        lam = np.array([_g(poly, y, f"lambda_{a}_{f}")[0] for a in "uv"])
        J_Om = kin[f"JOmega_{f}"]
        dr = _g(poly, y, f"delta_r_{f}")[0]
        eta = fp.eta * np.pi * (2 * fp.r * dr - dr**2)
        twist = -2 * eta * (n_out @ (w - J_Om @ qd)) * (J_Om.T @ n_out)
        res = (-kin[f"J0_{f}"].T @ n_out * _g(poly, y, f"Delta_f_{f}")[0] + rows.T @ dl
               + fp.r * _g(poly, y, "Q")[0] * _g(poly, y, f"Delta_N_{f}")
               + np.array(fp.C) @ qd + terms[f"H_{f}"] @ qdd
               + terms["bias"].ravel()[col:col + n] + twist)
        largest = max(np.abs(kin[f"J0_{f}"].T @ n_out * _g(poly, y, f"f_{f}")[0]).max(),
                      np.abs(rows.T @ lam).max())
        assert np.abs(res).max() <= 1e-12 * largest, f
        col += n


def test_polyhedron_on_the_box_model_refused():
    """A polyhedron given to the box model is an error, not a note (the box would run)."""
    data = {k: v for k, v in example("box").items() if k != "model"}
    with pytest.raises(ConfigError, match="polyhedral model.*three_finger_polyhedron"):
        tp.from_dict(data)


def test_polyhedral_hand_file():
    """hands/three_finger_polyhedron.toml extends three_finger.toml: the same fingers and
    defaults, each face a run-time PolyFace; bad shape keys are one HandError line."""
    from derive import hand as hd
    poly, box = hd.shipped("three_finger_polyhedron"), hd.shipped("three_finger")
    assert poly.polyhedral and not box.polyhedral
    assert [f.name for f in poly.fingers] == [f.name for f in box.fingers]
    assert [f.joints for f in poly.fingers] == [f.joints for f in box.fingers]
    assert all(isinstance(f.face, hd.PolyFace) and f.face.max_edges == 6 for f in poly.fingers)
    assert poly.fingers[0].defaults["C"] == box.fingers[0].defaults["C"]
    assert box.source in poly.source           # the manifest's hash covers both files
    text = (ROOT / "hands" / "three_finger_polyhedron.toml").read_text()
    for bad, words in ((text.replace('"polyhedron"', '"sphere"'), "object_shape"),
                       (text.replace("max_edges = 6", "max_edges = 2"), "at least 3 edges"),
                       (text.replace('"three_finger.toml"', '"nowhere.toml"'), "cannot be read")):
        with pytest.raises(hd.HandError, match=words) as exc:
            hd.parse_hand(bad, "hand", ROOT / "hands")
        assert "\n" not in str(exc.value)


def test_validity_is_the_face_polygon(poly):
    """The compiled validity function at random states of random wedges equals, check by
    check, Δr_j, r_j − Δr_j and the contact centre's distance inside each edge of its face
    polygon, computed here from the polygon's vertices (counter-clockwise in (u, v): the
    cross product of the edge with the point), to 1e-15 m; padded rows are 1. So `left_face`
    fires exactly when the contact centre leaves its face's polygon."""
    rng = np.random.default_rng(154)
    for _ in range(10):
        data = example("wedge")
        data["object"]["wedge"]["angle"] = float(rng.uniform(-20, 55))
        P = tp.from_dict(data)
        faces = face_params.resolve({**tp._raw_flatten(data, {"object"}), "object.m": 0.05},
                                   poly.manifest, set()).faces
        x, p = random_state(poly, P, rng, consistent=False)
        g = np.asarray(poly.function("validity")(x, p)).ravel()
        y = poly.outputs_of(x, p)
        expected = []
        for f, rec in zip(poly.fingers, poly.manifest["fingers"]):
            dr = _g(poly, y, f"delta_r_{f}")[0]
            uv = np.array([_g(poly, y, f"{a}_{f}")[0] for a in "uv"])
            poly_uv = next(fc for fc in faces if fc.name == data["object"]["contacts"][f]).polygon
            inside = []
            for k in range(len(poly_uv)):
                d = poly_uv[(k + 1) % len(poly_uv)] - poly_uv[k]
                w = uv - poly_uv[k]
                inside.append((d[0] * w[1] - d[1] * w[0]) / np.hypot(*d))
            inside += [1.0] * (rec["face"]["max_edges"] - len(inside))
            expected += [dr, P.finger(f).r - dr] + inside
        np.testing.assert_allclose(g, expected, rtol=0, atol=1e-15)


# --- docs/README-objects.md's tables against what the code computes now ------------------

def _check_row(r: dict, prefix: str) -> None:
    """A table row of docs/README-objects.md against wedge_sweep.row()'s numbers now. Same code,
    same steps: equal bit for bit on the machine that wrote the JSON; rel 1e-6 leaves room
    for another compiler's rounding carried through the adaptive steps (1.8e-10 absolute
    over 5 s in the box check), far below the digits shown. The net force / peak ratio is
    rounding-level at the end (≤ 1e-8), so only its decade is compared, as in the box check.
    These are the tolerances stored in objects.json (docsgen/sources/objects.py TOLERANCE)."""
    assert tp.table1().integrator.dt_out == 1e-3     # the grid the settle tolerance assumes
    fresh = {f"{prefix}_class": r["class"].replace("_", " "),
             f"{prefix}_certificate": "passed" if r["certificate"] else "FAILED",
             f"{prefix}_speed": r["speed"], f"{prefix}_dF": r["dF"],
             f"{prefix}_wrench": r["wrench"],
             **{f"{prefix}_f_{f}": v for f, v in zip(("index", "middle", "thumb"), r["forces"])}}
    # a sample time, or never both
    if r["settle"] is None or DOCS.get(f"{prefix}_settle") is None:
        assert r["settle"] is None and DOCS.get(f"{prefix}_settle") is None
    else:
        fresh[f"{prefix}_settle"] = r["settle"]
    assert_matches("objects", fresh)


@pytest.mark.slow
@pytest.mark.parametrize("name, prefix", [("box", "box"), ("wedge", "ex_wedge"),
                                          ("hexagonal_prism", "prism")])
def test_examples_table_is_what_the_runs_give(name, prefix):
    ws = load_script(EXAMPLES / "wedge_sweep.py")
    r = ws.row(name, ws.config(name), ws.T_END)
    _check_row(r, prefix)
    assert_matches("objects", {f"{prefix}_dN": r["dN"]})


@pytest.mark.slow
@pytest.mark.parametrize("angle", [-25.0, -20.0, 15.0, 20.0, 55.0])
def test_wedge_angle_rows_are_what_the_runs_give(angle):
    """The rows at the edges of the wedge-angle map's classes: the last invalid initial
    grasp, the lowest valid angle, the last converged, the first not settled, the last."""
    ws = load_script(EXAMPLES / "wedge_sweep.py")
    data = copy.deepcopy(ws.config("wedge"))
    data["object"]["wedge"]["angle"] = angle
    r = ws.row(f"{angle:g}°", data, ws.T_END)
    key = f"m{-angle:g}" if angle < 0 else f"{angle:g}"
    if angle < DOCS["wedge_lowest_valid"]:
        assert r["class"].replace("_", " ") == DOCS["wedge_invalid_class"]
        assert angle <= DOCS["wedge_invalid_last"]
        return
    _check_row(r, f"wedge_{key}")
