"""Smooth convex objects (docs/model.md §16): the three_finger_surface model against formulas
written here — a sphere's closed-form contact (distance, normal, the rolling of a sphere on
a sphere), rigid-body slip, the flat face as the large-sphere limit (three_finger_polyhedron
at the tangent planes), the superellipsoid's mass properties by quadrature — the sphere's
rotational symmetry along a run, the examples' certificates, and bad shapes refused."""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy import integrate

from conftest import random_rotation
from tripfinger.base.errors import ConfigError
from tripfinger.commands import cli
from tripfinger.compiled.model import load
from tripfinger.config import params as tp
from tripfinger.config import surface
from tripfinger.config.state import R_from_quat, config_state, velocity_indices
from tripfinger.run.simulate import simulate

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples" / "objects"
SURF = "three_finger_surface"
FINGERS = ("index", "middle", "thumb")


def example(name: str) -> dict:
    return tomllib.loads((EXAMPLES / f"{name}.toml").read_text())


@pytest.fixture(scope="module")
def surf():
    return load(SURF)


def sphere_params(radius=0.0129, **over) -> tp.Params:
    return tp.from_dict({"model": {"name": SURF}, "object": {"shape": "sphere",
                                                             "radius": radius}}, over)


def random_sphere_state(model, P, rng):
    """A configuration near the example's grasp (joint angles ± 0.05 rad, a random object
    orientation), σ at the closest points, random velocities."""
    over = {f"{f.name}.q0": tuple(np.asarray(f.q0) + rng.uniform(-0.05, 0.05, len(f.q0)))
            for f in P.hand}
    over["object.R0"] = tuple(map(tuple, random_rotation(rng)))
    P = P.with_values(**over)
    p = tp.pack(P, model.manifest)
    x = config_state(model, P)
    x[velocity_indices(model)] = rng.normal(scale=0.3, size=len(velocity_indices(model)))
    return x, p, P


def closed_form_sphere(model, x, p, R_s):
    """Per finger, from the generated kinematics only: the sphere's Δr = r + R_s − |x_0 − x|,
    the outward normal, ṗ of the tip centre in the object frame and the closed-form rate of
    the contact point on a sphere, ċ = R_s/|p| (I − n nᵀ) ṗ (a sphere rolling on a sphere:
    the contact point follows the tip centre's direction)."""
    kin = model.kinematics(x, p)
    R = R_from_quat(x[model.state["object.quat"].slice])
    xo, xd = x[model.state["object.x"].slice], x[model.state["object.xd"].slice]
    w = x[model.state["object.w"].slice]
    out = {}
    for f in FINGERS:
        x0 = kin[f"x0_{f}"].ravel()
        qd = x[model.state[f"{f}.qd"].slice]
        p_obj = R.T @ (x0 - xo)
        n = p_obj / np.linalg.norm(p_obj)
        p_dot = R.T @ (kin[f"J0_{f}"] @ qd - xd) - np.cross(w, p_obj)
        c_dot = R_s / np.linalg.norm(p_obj) * (p_dot - n * (n @ p_dot))
        out[f] = dict(n=R @ n, n_obj=n, c_dot=c_dot, x0=x0, R=R,
                      delta_r=P_r(p, model, f) + R_s - np.linalg.norm(p_obj))
    return out


def P_r(p, model, f):
    return p[model.parameters[f"{f}.r"]["offset"]]


def sigma_rate_of(c_dot, n):
    """(u̇, v̇) of the chart d(u, v) = (cos v cos u, cos v sin u, sin v) from ḋ = ċ/R_s."""
    d, dd = n, c_dot
    u_dot = (d[0] * dd[1] - d[1] * dd[0]) / (d[0] ** 2 + d[1] ** 2)
    v_dot = dd[2] / np.sqrt(d[0] ** 2 + d[1] ** 2)
    return np.array([u_dot, v_dot])


# --- item 3: a sphere's contact against its closed form -----------------------------------

def test_sphere_contact_against_closed_form(surf):
    """Δr, the contact normal and σ̇ of the generated model equal the sphere's closed forms at
    random states. Tolerances: Δr and n are O(1e-2 m) quantities computed in a few dozen
    operations (1e-15 m, 1e-12); σ̇ comes from G⁻¹ with cond(G) ≈ 1 on a sphere (1e-9 rad/s
    on rates of O(10 rad/s))."""
    rng = np.random.default_rng(26)
    R_s = 0.0129
    P0 = sphere_params(R_s)
    for _ in range(10):
        x, p, P = random_sphere_state(surf, P0, rng)
        y = surf.outputs_of(x, p)
        xdot = surf.c_rhs(x, p)
        grasp = surf.function("grasp").call({"x": x, "p": p})
        cf = closed_form_sphere(surf, x, p, R_s)
        for f in FINGERS:
            assert abs(y[surf.outputs[f"delta_r_{f}"].slice][0] - cf[f]["delta_r"]) < 1e-15
            frame = np.asarray(grasp[f"frame_{f}"])
            assert np.allclose(-frame[:, 0], cf[f]["n"], atol=1e-12)
            sig_dot = xdot[surf.state[f"{f}.sigma"].slice]
            want = sigma_rate_of(cf[f]["c_dot"] / R_s, cf[f]["n_obj"])
            assert np.allclose(sig_dot, want, rtol=1e-9, atol=1e-9), (f, sig_dot, want)
            kappa = y[surf.outputs[f"curvature_{f}"].slice]
            assert np.allclose(kappa, 1 / R_s, rtol=1e-9)


def test_rows_are_rigid_body_slip(surf):
    """A v equals the tangential velocity difference of the two material points at the contact
    centre, computed here from the generated J_0, J_Ω and the object's rigid motion
    (1e-12 m/s on velocities of O(0.1 m/s))."""
    rng = np.random.default_rng(7)
    P0 = tp.from_dict(example("superellipsoid"))
    for _ in range(5):
        x, p, P = random_sphere_state(surf, P0, rng)
        kin = surf.kinematics(x, p)
        grasp = surf.function("grasp").call({"x": x, "p": p})
        Av = kin["A"] @ x[velocity_indices(surf)]
        R = R_from_quat(x[surf.state["object.quat"].slice])
        xo, xd = x[surf.state["object.x"].slice], x[surf.state["object.xd"].slice]
        w = R @ x[surf.state["object.w"].slice]
        for j, f in enumerate(FINGERS):
            qd = x[surf.state[f"{f}.qd"].slice]
            xc = np.asarray(grasp[f"point_{f}"]).ravel()
            x0 = kin[f"x0_{f}"].ravel()
            tip = kin[f"J0_{f}"] @ qd + np.cross(kin[f"JOmega_{f}"] @ qd, xc - x0)
            obj = xd + np.cross(w, xc - xo)
            frame = np.asarray(grasp[f"frame_{f}"])
            assert np.allclose(Av[2 * j:2 * j + 2], frame[:, 1:].T @ (tip - obj), atol=1e-12)


def test_sigma_follows_the_tip_direction_along_a_run():
    """On a sphere the closest point is the tip centre's direction: the integrated σ(t) of a
    1 s run stays the direction's chart angles (to 1e-8 rad: the drift term β g holds the
    holonomic residual at the integrator's tolerance), and the run's certificate passes."""
    P = tp.from_dict(example("sphere"))
    res = simulate(P, t_end=1.0)
    assert res.ok and res.certificate.passed
    m = res.model
    for k, t in enumerate(res.times[::20]):
        i = 20 * k
        x = res.x[i]
        kin = m.kinematics(x, tp.pack(P, m.manifest))
        R = R_from_quat(x[m.state["object.quat"].slice])
        for f in FINGERS:
            d = R.T @ (kin[f"x0_{f}"].ravel() - x[m.state["object.x"].slice])
            want = [np.arctan2(d[1], d[0]), np.arctan2(d[2], np.hypot(d[0], d[1]))]
            assert np.allclose(x[m.state[f"{f}.sigma"].slice], want, atol=1e-8), (t, f)


def test_sphere_rotation_does_not_matter():
    """A sphere turned by any rotation is the same object: the fingers' joint angles and the
    centre's path of a 1 s run do not change (to 1e-6 relative, the global error of rtol =
    1e-8 through different step sequences, well above it in the chart's coordinates)."""
    rng = np.random.default_rng(3)
    P = tp.from_dict(example("sphere"))
    Q = random_rotation(rng)
    a = simulate(P, t_end=1.0)
    b = simulate(P.with_values(**{"object.R0": tuple(map(tuple, Q)),
                                  "object.I": P.object.I}), t_end=1.0)
    assert a.ok and b.ok
    for f in FINGERS:
        qa, qb = a.state(f"{f}.q")[-1], b.state(f"{f}.q")[-1]
        assert np.allclose(qa, qb, rtol=0, atol=1e-6), (f, qa - qb)
    assert np.allclose(a.state("object.x")[-1], b.state("object.x")[-1], atol=1e-8)
    # the quaternions differ by Q: R_b(t) = R_a(t) Q
    Ra = R_from_quat(a.state("object.quat")[-1])
    Rb = R_from_quat(b.state("object.quat")[-1])
    assert np.allclose(Rb, Ra @ Q, atol=1e-6)


# --- item 3: the large sphere approaches the flat face ------------------------------------

def _tangent_plane_twin(P_s: tp.Params, x, surf, poly):
    """three_finger_polyhedron at the same state, every finger's face the tangent plane of
    the sphere at its contact (normal, tangents and offset from the surface model)."""
    p = tp.pack(P_s, surf.manifest)
    grasp = surf.function("grasp").call({"x": x, "p": p})
    R = R_from_quat(x[surf.state["object.quat"].slice])
    xo = x[surf.state["object.x"].slice]
    over = {"model.name": "three_finger_polyhedron"}
    for f in FINGERS:
        fr = R.T @ np.asarray(grasp[f"frame_{f}"])
        c = R.T @ (np.asarray(grasp[f"point_{f}"]).ravel() - xo)
        n = -fr[:, 0]
        over.update({f"{f}.face_normal": tuple(n), f"{f}.face_u": tuple(fr[:, 1]),
                     f"{f}.face_v": tuple(fr[:, 2]), f"{f}.face_offset": float(n @ c)})
    d = P_s.to_dict()
    d["object"] = {k: v for k, v in d["object"].items()
                   if k not in ("semi_axes", "exponents", "shape", "radius")}
    d["model"] = {k: v for k, v in d["model"].items() if k != "name"}
    Pp = tp.from_dict(d, over)
    xp = x[: poly.nx]    # same layout up to ∫dissipation; σ follows on the surface model
    return Pp, xp


def test_large_sphere_approaches_the_flat_face(surf):
    """At the same state, the index finger's rows and drift term Ȧv on a sphere of radius R
    and on its tangent plane (three_finger_polyhedron) agree: A exactly at the contact (same
    normal, tangents and Δr), Ȧv to O(1/R) — the curvature term of the contact equations,
    ṅ = ċ/R with ċ the contact point's velocity over the surface. With the object not
    turning (see below) the difference falls as R⁻¹: fitted slope −1 ± 0.05 over
    R = 0.1 … 10 m."""
    poly = load("three_finger_polyhedron")
    rng = np.random.default_rng(11)
    base = sphere_params(0.0129)
    x0, _, _ = random_sphere_state(surf, base, rng)
    # the object does not turn: a sphere turning about its centre at w moves its surface
    # past the finger at R w, while the tangent plane turns with it (no common limit)
    x0[surf.state["object.w"].slice] = 0.0
    diffs, radii = [], [0.1, 1.0, 10.0]
    for R_s in radii:
        P = sphere_params(R_s)
        x = x0.copy()
        # move the centre so that the index tip keeps its pose against the surface
        kin = surf.kinematics(x, tp.pack(P, surf.manifest))
        R = R_from_quat(x[surf.state["object.quat"].slice])
        n = R[:, 0]
        x[surf.state["object.x"].slice] = kin["x0_index"].ravel() - (R_s + 0.0098) * n
        P = P.with_values(**{"object.x0": tuple(x[surf.state["object.x"].slice]),
                             "object.R0": tuple(map(tuple, R))})
        p = tp.pack(P, surf.manifest)
        surface.solve_sigma(surf, x, p)
        Pp, xp = _tangent_plane_twin(P, x, surf, poly)
        pp = tp.pack(Pp, poly.manifest)
        ts = surf.function("terms").call({"x": x, "p": p})
        tq = poly.function("terms").call({"x": xp, "p": pp})
        assert np.allclose(np.asarray(ts["A"])[:2], np.asarray(tq["A"])[:2], atol=1e-12)
        diffs.append(abs(np.asarray(ts["Adot_v"])[:2] - np.asarray(tq["Adot_v"])[:2]).max())
    slope = np.polyfit(np.log(radii), np.log(diffs), 1)[0]
    assert abs(slope + 1) < 0.05, (diffs, slope)


# --- item 1: mass properties, shapes, refusals ---------------------------------------------

@pytest.mark.parametrize("semi,ex", [((0.01, 0.013, 0.02), (1.0, 1.0)),
                                     ((0.012, 0.011, 0.0125), (0.5, 0.5)),
                                     ((0.01, 0.02, 0.015), (0.3, 0.8))])
def test_mass_properties_against_quadrature(semi, ex):
    """The beta-function volume and inertia against ∫ρ³/3 dΩ and ∫ρ⁵/5 (|d|²I − ddᵀ) dΩ over
    the directions, ρ(d) = F(d)^(−e1/2) written here (1e-7 relative: the quadrature's
    tolerance)."""
    a, b, c = semi
    e1, e2 = ex

    def rho(u, v):
        d = np.array([np.cos(v) * np.cos(u), np.cos(v) * np.sin(u), np.sin(v)])
        F = (abs(d[0] / a) ** (2 / e2) + abs(d[1] / b) ** (2 / e2)) ** (e2 / e1) \
            + abs(d[2] / c) ** (2 / e1)
        return F ** (-e1 / 2), d

    def integral(fn):
        return integrate.dblquad(lambda v, u: fn(*rho(u, v)) * np.cos(v), 0, 2 * np.pi,
                                 -np.pi / 2, np.pi / 2, epsabs=0, epsrel=1e-9)[0]

    V = integral(lambda r, d: r**3 / 3)
    Ixx = integral(lambda r, d: r**5 / 5 * (d[1] ** 2 + d[2] ** 2))
    Izz = integral(lambda r, d: r**5 / 5 * (d[0] ** 2 + d[1] ** 2))
    mp = surface.mass_properties(semi, ex)
    assert mp.volume == pytest.approx(V, rel=1e-7)
    assert mp.inertia[0, 0] == pytest.approx(Ixx, rel=1e-7)
    assert mp.inertia[2, 2] == pytest.approx(Izz, rel=1e-7)


def test_sphere_shape_is_the_ellipsoid_with_equal_axes():
    """The configuration shorthands meet: a sphere of radius R, the ellipsoid (R, R, R) and
    the superellipsoid (R, R, R) with exponents (1, 1) give one parameter vector, and the
    uniform sphere's inertia is 2/5 m R²."""
    R = 0.0129
    packs = []
    for obj in ({"shape": "sphere", "radius": R},
                {"shape": "ellipsoid", "semi_axes": [R, R, R]},
                {"shape": "superellipsoid", "semi_axes": [R, R, R], "exponents": [1.0, 1.0]}):
        P = tp.from_dict({"model": {"name": SURF}, "object": obj})
        packs.append(tp.pack(P, load(SURF).manifest))
        assert np.allclose(np.diag(P.object.I), 0.4 * P.object.m * R**2, rtol=1e-12)
    assert np.array_equal(packs[0], packs[1]) and np.array_equal(packs[0], packs[2])


def test_allowed_exponents_keep_the_surface_convex(surf):
    """Over the allowed exponents the principal curvatures at the contact are ≥ 0 for every
    direction sampled (convex); at e = 2.5 (refused) some are < 0 — the refusal is needed."""
    P0 = tp.from_dict(example("superellipsoid"))
    p0 = tp.pack(P0, surf.manifest)
    x = config_state(surf, P0)
    off = surf.parameters["object.exponents"]["offset"]
    grid = [(u, v) for u in np.linspace(-3, 3, 13) for v in np.linspace(-1.2, 1.2, 7)]

    def kappas(e1, e2):
        p = p0.copy()
        p[off:off + 2] = (e1, e2)
        out = []
        for u, v in grid:
            x[surf.state["index.sigma"].slice] = (u, v)
            out.append(surf.outputs_of(x, p)[surf.outputs["curvature_index"].slice])
        return np.array(out)

    for e1, e2 in [(0.1, 0.1), (0.3, 1.0), (1.0, 0.2), (1.0, 1.0)]:
        assert kappas(e1, e2).min() >= -1e-9, (e1, e2)
    assert kappas(2.5, 2.5).min() < 0


@pytest.mark.parametrize("setting,words", [
    ("object.exponents=[1.5, 0.5]", ["object.exponents[0] = 1.5", "[0.1, 1]", "convex"]),
    ("object.exponents=[0.5, 0.05]", ["object.exponents[1] = 0.05", "[0.1, 1]"]),
])
def test_bad_exponents_refused_with_one_line(capsys, setting, words):
    rc = cli.main(["simulate", "--config", str(EXAMPLES / "superellipsoid.toml"), "--set",
                   setting, "--out", "nowhere"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "Traceback" not in err
    for w in words:
        assert w in err


@pytest.mark.parametrize("obj,words", [
    ({"shape": "cube", "radius": 0.01}, ["object.shape = 'cube'", "sphere"]),
    ({"shape": "sphere"}, ["object.radius"]),
    ({"shape": "ellipsoid", "semi_axes": [0.01, 0.01, 0.01], "exponents": [0.5, 0.5]},
     ["object.exponents", "ellipsoid"]),
    ({"radius": 0.01}, ["object.radius", "object.shape"]),
])
def test_bad_shapes_refused(obj, words):
    with pytest.raises(ConfigError) as exc:
        tp.from_dict({"model": {"name": SURF}, "object": obj})
    for w in words:
        assert w in str(exc.value)


def test_box_model_refuses_a_sphere():
    with pytest.raises(ConfigError, match="three_finger_surface"):
        tp.from_dict({"object": {"shape": "sphere", "radius": 0.01}})


# --- item 2: every example runs with its certificate --------------------------------------

@pytest.mark.parametrize("name", ["sphere", "ellipsoid", "superellipsoid"])
def test_examples_pass_their_certificate(name):
    """Each example grasps for 1 s (2 s in the slow variant below): status success, the energy
    balance (45) and |A v| inside the certificate's tolerances, the holonomic residual g at
    rounding (|g| < 1e-15 m², ≈ 1e-11 of |τ|·|p − c|)."""
    res = simulate(tp.from_dict(example(name)), t_end=1.0)
    assert res.status == "success" and res.certificate.passed, res.status
    for f in FINGERS:
        assert np.abs(res.output(f"chart_residual_{f}")).max() < 1e-15


def _drawn_on_the_sphere(res) -> None:
    """Every drawn vertex lies on the sphere (|p − x| = R to 1e-12 relative: the chart at
    rounding) at the trajectory's pose, and every mesh normal points outwards."""
    from tripfinger.plotting import animate
    n = len(res.t)
    _, _, ps = animate.render_frames(res, [0, n - 1])
    for pose, k in zip(ps, (0, n - 1)):
        centre = res.state("object.x")[k]
        assert np.allclose(np.linalg.norm(pose.corners - centre, axis=1), 0.0129, rtol=1e-12)
        for idx, normal in pose.faces:
            assert (pose.corners[list(idx)].mean(axis=0) - centre) @ normal > 0


def test_animate_draws_the_surface():
    _drawn_on_the_sphere(simulate(tp.from_dict(example("sphere")), t_end=0.05))


@pytest.mark.slow
def test_animate_command_on_the_sphere(tmp_path):
    """simulate + animate through the CLI: the GIF and still are written, the surface drawn."""
    from tripfinger.plotting import animate
    from tripfinger.storage import reader
    out = tmp_path / "run"
    assert cli.main(["simulate", "--config", str(EXAMPLES / "sphere.toml"), "--t-end", "0.2",
                     "--out", str(out), "-q"]) == 0
    assert cli.main(["animate", str(out), "--every", "100", "-q"]) == 0
    assert (out / animate.GIF).is_file() and (out / animate.STILL).is_file()
    _drawn_on_the_sphere(reader.load(out))


def test_a_smooth_object_round_trips_through_tuned_toml():
    """tune's tuned.toml of the superellipsoid example holds its shape (semi_axes, exponents,
    m, I as blocks) and reads back as the same configuration."""
    from tripfinger.commands import tune_command as tc
    P = tp.from_dict(example("superellipsoid"))
    text = tc.toml_text(P, {})
    again = tp.from_dict(tomllib.loads(text))
    assert again.to_dict() == P.to_dict()
    assert again.object.shape == P.object.shape
