"""pytest suite of the Python bindings (run by .ci/run after `maturin build`)."""

import os
import pathlib

import numpy as np
import pytest

import dexgrasp

ROOT = pathlib.Path(__file__).resolve().parents[3]
ALLEGRO = ROOT / "fixtures" / "hands" / "allegro"
PEBBLE = ROOT / "fixtures" / "objects" / "pebble.obj"


def tripod(n: int):
    """n symmetric three-finger grasps on the unit circle, tilted by growing angles."""
    a = np.linspace(0, 2 * np.pi, 4)[:3]
    p = np.stack([np.cos(a), np.sin(a), np.zeros(3)], axis=1)
    contacts = np.repeat(p[None], n, axis=0)
    normals = -contacts.copy()
    normals[:, :, 2] = np.linspace(0.0, 2.0, n)[:, None]
    return contacts, normals


def test_quality_matches_force_closure_and_is_batched():
    c, n = tripod(50)
    r = dexgrasp.quality(c, n, mu=0.5)
    assert set(r) == {"q", "q_signed", "force_closure", "rank"}
    assert r["q"].shape == (50,) and r["force_closure"].dtype == bool
    assert r["force_closure"][0] and r["q"][0] > 0
    # Q > 0 exactly when force-closed; Q̃ equals Q where positive.
    assert np.array_equal(r["force_closure"], r["q"] > 0)
    pos = r["q"] > 0
    assert np.allclose(r["q"][pos], r["q_signed"][pos])
    # Frictionless, a planar tripod resists nothing out of its plane.
    assert not dexgrasp.quality(c[:1], n[:1], mu=0.0)["force_closure"][0]


def test_critical_mu_is_monotone_in_the_tilt():
    c, n = tripod(8)
    mu = dexgrasp.critical_mu(c, n, step=0.01, max=2.0)
    finite = mu[np.isfinite(mu)]
    assert len(finite) >= 2
    assert np.all(np.diff(finite) >= -1e-12)
    r = dexgrasp.quality(c, n, mu=float(np.nanmax(mu)))
    assert r["force_closure"][np.isfinite(mu)].all()


def test_bad_input_raises_the_toolkit_error():
    c, n = tripod(2)
    with pytest.raises(dexgrasp.DexgraspError, match="friction"):
        dexgrasp.quality(c, n, mu=-1.0)
    with pytest.raises(dexgrasp.DexgraspError, match="shape"):
        dexgrasp.quality(c, n[:, :2])
    bad = n.copy()
    bad[0, 0] = np.nan
    with pytest.raises(dexgrasp.DexgraspError, match="not finite"):
        dexgrasp.quality(c, bad)
    with pytest.raises(dexgrasp.DexgraspError):
        dexgrasp.load_mesh("/no/such/mesh.obj")
    with pytest.raises(dexgrasp.DexgraspError, match="joint values"):
        dexgrasp.Hand(str(ALLEGRO / "allegro_right.urdf"), str(ALLEGRO / "allegro_right.ron")).forward([0.0])
    assert issubclass(dexgrasp.DexgraspError, ValueError)


def test_meshes_and_multilevel_planning():
    v, f, warnings = dexgrasp.load_mesh(str(PEBBLE))
    assert v.shape[1] == 3 and f.shape[1] == 3 and f.dtype == np.uint32
    assert f.max() < len(v)
    r = dexgrasp.plan_mesh(str(PEBBLE), contacts=3, levels=2, runs=2, seed=1)
    assert r["contacts"].shape == (3, 3) and r["normals"].shape == (3, 3)
    assert np.allclose(np.linalg.norm(r["normals"], axis=1), 1.0)
    # Contacts lie on the mesh: each is a face midpoint of the input.
    mids = v[f].mean(axis=1)
    for p in r["contacts"]:
        assert np.min(np.linalg.norm(mids - p, axis=1)) < 1e-9
    again = dexgrasp.plan_mesh(str(PEBBLE), contacts=3, levels=2, runs=2, seed=1)
    assert again["faces"] == r["faces"], "seeded runs repeat"


def test_hand_kinematics():
    h = dexgrasp.Hand(str(ALLEGRO / "allegro_right.urdf"), str(ALLEGRO / "allegro_right.ron"))
    lo, hi = h.limits
    assert len(h.dof_names) == 16 == len(lo) == len(hi)
    q = list((lo + hi) / 2)
    poses = h.forward(q)
    assert all(m.shape == (4, 4) for m in poses.values())
    for m in poses.values():
        assert np.allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3), atol=1e-9)
    p, n = h.fingertips(q)
    assert p.shape == (len(h.fingertip_names), 3)
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    assert "16 DOFs" in repr(h)


def test_hfts_planning_with_a_hand_on_a_mesh(egg):
    obj = egg
    planner = dexgrasp.HandPlanner(
        str(ALLEGRO / "allegro_right.urdf"), str(ALLEGRO / "allegro_right.ron"), samples=20000, cache=False
    )
    assert len(planner) > 1000
    grasps = planner.plan(str(obj), grasps=1, attempts=8, points=8000, seed=3)
    again = planner.plan(str(obj), grasps=1, attempts=8, points=8000, seed=3)
    assert len(grasps) == 1, "a seeded plan on an egg finds a grasp within 8 attempts"
    assert [g["joints"] for g in grasps] == [g["joints"] for g in again], "seeded plans repeat"
    for g in grasps:
        assert g["contacts"].shape == (3, 3) and g["pads"].shape == (3, 3)
        # Accepted: every pad within 2 mm of its contact.
        assert np.all(np.linalg.norm(g["pads"] - g["contacts"], axis=1) <= 0.002 + 1e-9)
        assert set(g["joints"]) == set(dexgrasp.Hand(str(ALLEGRO / "allegro_right.urdf"), str(ALLEGRO / "allegro_right.ron")).dof_names)
        assert np.isclose(np.linalg.norm(g["hand_pose"]["rotation"]), 1.0)
    with pytest.raises(dexgrasp.DexgraspError):
        planner.plan("/no/such.obj")
    with pytest.raises(dexgrasp.DexgraspError):
        planner.plan(str(obj), grasps=0)


def test_plan_by_closing_the_barrett(tmp_path):
    """`close=True`: paper C's execution — the Barrett closes onto a 15 cm pebble and the grasp
    sits at the contacts the closed fingers make."""
    barrett = ROOT / "fixtures" / "hands" / "barrett"
    lines = []
    for line in PEBBLE.read_text().splitlines():
        if line.startswith("v "):
            x, y, z = (0.075 * float(t) for t in line.split()[1:4])
            line = f"v {x} {y} {z}"
        lines.append(line)
    obj = tmp_path / "pebble_15cm.obj"
    obj.write_text("\n".join(lines) + "\n")
    planner = dexgrasp.HandPlanner(
        str(barrett / "bh8_282.urdf"), str(barrett / "bh8_282.ron"), samples=40000, cache=False
    )
    grasps = planner.plan(str(obj), grasps=1, attempts=12, points=8000, seed=1, close=True)
    assert len(grasps) == 1
    g = grasps[0]
    assert g["retargeted"] and g["q"] > 0.0
    # Within two fingertip sizes (10 mm pads) of the planned contacts.
    assert np.all(np.asarray(g["position_errors"]) <= 0.02 + 1e-9)


def test_gaussian_mixture_fits_selects_samples_and_regresses():
    rng = np.random.default_rng(1)
    a = rng.multivariate_normal([0.0, 0.0], [[1.0, 0.8], [0.8, 1.0]], size=1500)
    b = rng.multivariate_normal([5.0, -3.0], [[0.3, 0.0], [0.0, 0.2]], size=1000)
    x = np.vstack([a, b])
    g = dexgrasp.GaussianMixture.fit(x, seed=2)  # BIC picks the count
    assert len(g.weights) == 2
    assert g.means.shape == (2, 2) and g.covariances.shape == (2, 2, 2)
    assert np.isclose(g.weights.sum(), 1.0)
    big = int(np.argmax(g.weights))
    assert np.allclose(g.means[big], [0.0, 0.0], atol=0.1)
    ll = g.score_samples(x)
    assert ll.shape == (2500,) and np.all(np.isfinite(ll))
    assert np.isclose(g.bic(x), -2 * ll.sum() + (1 + 2 * 2 + 2 * 3) * np.log(2500))
    s1, s2 = g.sample(100, seed=4), g.sample(100, seed=4)
    assert s1.shape == (100, 2) and np.array_equal(s1, s2)
    # Regression of coordinate 1 on coordinate 0 near the first cluster: E[y | x] ≈ 0.8 x.
    mean, cov = g.regress(np.array([[0.5], [-0.5]]), [0])
    assert mean.shape == (2, 1) and cov.shape == (2, 1, 1)
    assert np.allclose(mean[:, 0], [0.4, -0.4], atol=0.1)
    assert g.overlap_isotropic([0.0, 0.0], 0.1) > 0.0
    with pytest.raises(dexgrasp.DexgraspError):
        dexgrasp.GaussianMixture.fit(np.array([[np.nan, 1.0]]))
    with pytest.raises(dexgrasp.DexgraspError):
        dexgrasp.GaussianMixture.fit(x[:3], components=5)


def test_learned_planner_bootstraps_saves_loads_and_plans(tmp_path):
    sdh = ROOT / "fixtures" / "hands" / "sdh"
    urdf, ron = str(sdh / "sdh.urdf"), str(sdh / "sdh.ron")
    lp = dexgrasp.LearnedPlanner.bootstrap(urdf, ron, samples=3000, seed=1)
    path = tmp_path / "heuristic.json"
    lp.save(str(path))
    again = dexgrasp.LearnedPlanner(urdf, ron, str(path))
    ball = str(ROOT / "fixtures" / "objects" / "paper-d" / "ball.obj")
    a = lp.plan(ball, grasps=1, attempts=8, points=10000, seed=2)
    b = again.plan(ball, grasps=1, attempts=8, points=10000, seed=2)
    assert len(a) == 1, "the bootstrap heuristic grasps a 70 mm ball within 8 attempts"
    assert [g["joints"] for g in a] == [g["joints"] for g in b], "a saved heuristic plans the same"
    assert np.all(np.linalg.norm(a[0]["pads"] - a[0]["contacts"], axis=1) <= 0.002 + 1e-9)
    with pytest.raises(dexgrasp.DexgraspError, match="another hand"):
        dexgrasp.LearnedPlanner(str(ALLEGRO / "allegro_right.urdf"), str(ALLEGRO / "allegro_right.ron"), str(path))
