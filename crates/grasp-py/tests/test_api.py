"""The rest of the Python API: sensitivity, Jacobians, fingertip spaces and hierarchies,
reachability queries, database files, the stability model — and stubs that match the module."""

import ast
import json
import pathlib

import numpy as np
import pytest

import dexgrasp

ROOT = pathlib.Path(__file__).resolve().parents[3]
ALLEGRO = ROOT / "fixtures" / "hands" / "allegro"
HAND = (str(ALLEGRO / "allegro_right.urdf"), str(ALLEGRO / "allegro_right.ron"))
STUBS = ROOT / "crates" / "grasp-py" / "python" / "dexgrasp" / "__init__.pyi"


@pytest.fixture(scope="module")
def planner():
    return dexgrasp.HandPlanner(*HAND, samples=20000, cache=False)


def random_grasps(g, m=3, seed=0):
    rng = np.random.default_rng(seed)
    c = rng.normal(size=(g, m, 3))
    c /= np.linalg.norm(c, axis=2, keepdims=True)
    n = -c + 0.3 * rng.normal(size=(g, m, 3))
    n /= np.linalg.norm(n, axis=2, keepdims=True)
    return c, n


def test_sensitivity_is_def_3_1_of_the_quality_curve():
    c, n = random_grasps(200, seed=1)
    a, b, steps = 0.2, 1.0, 20
    r = dexgrasp.sensitivity(c, n, mu=0.6, a=a, b=b, n=steps)
    assert set(r) == {"q", "s", "phi"} and r["s"].shape == (200,)
    # Def. 3.1 evaluated here from Q on the grid: the mean slope from the first µ with Q > 0.
    grid = a + (b - a) * np.arange(steps + 1) / steps
    qs = np.stack([dexgrasp.quality(c, n, mu=x)["q"] for x in grid], axis=1)
    delta = (b - a) / steps
    expected = np.zeros(200)
    for i in range(200):
        nz = np.nonzero(qs[i, :steps] != 0)[0]
        if len(nz):
            m0 = nz[0]
            expected[i] = np.mean(np.diff(qs[i, m0:]) / delta)
    assert np.allclose(r["s"], expected, rtol=1e-9, atol=1e-12)
    assert np.allclose(r["q"], dexgrasp.quality(c, n, mu=0.6)["q"])
    pos = (r["q"] > 0) & (r["s"] > 0)
    assert pos.sum() > 10, "some random grasps are force-closed at µ = 0.6"
    assert np.allclose(r["phi"][pos], r["q"][pos] / r["s"][pos])
    assert np.all(r["phi"][r["q"] == 0] == 0)
    for bad in [dict(a=1.0, b=0.5), dict(n=0), dict(mu=-0.1), dict(a=float("nan"))]:
        with pytest.raises(dexgrasp.DexgraspError):
            dexgrasp.sensitivity(c, n, **bad)


def test_jacobians_match_finite_differences():
    h = dexgrasp.Hand(*HAND)
    lo, hi = h.limits
    q = lo + (hi - lo) * np.linspace(0.3, 0.7, len(lo))
    eps = 1e-6
    for t, name in enumerate(h.fingertip_names):
        j = h.jacobian(list(q), t)
        jn = h.normal_jacobian(list(q), name)
        assert j.shape == (3, len(q)) == jn.shape
        assert np.array_equal(j, h.jacobian(list(q), name)), "index and name name the same tip"
        fd = np.zeros_like(j)
        fdn = np.zeros_like(j)
        for k in range(len(q)):
            up, down = q.copy(), q.copy()
            up[k] += eps
            down[k] -= eps
            (pu, nu), (pd, nd) = h.fingertips(list(up)), h.fingertips(list(down))
            fd[:, k] = (pu[t] - pd[t]) / (2 * eps)
            fdn[:, k] = (nu[t] - nd[t]) / (2 * eps)
        assert np.allclose(j, fd, atol=1e-6), name
        assert np.allclose(jn, fdn, atol=1e-6), name
        # A fingertip moves only with its own finger's joints.
        assert 0 < np.count_nonzero(np.abs(j).sum(axis=0) > 1e-12) < len(q)
    for bad in [99, "no_such_tip", 1.5]:
        with pytest.raises((dexgrasp.DexgraspError, TypeError)):
            h.jacobian(list(q), bad)
    with pytest.raises(dexgrasp.DexgraspError):
        h.jacobian(list(q)[:3], 0)


def test_fingertip_space_and_hierarchies(egg):
    fs = dexgrasp.FingertipSpace.from_mesh(str(egg), points=6000, seed=2)
    n = len(fs)
    assert 100 < n <= 6000 and fs.points.shape == (n, 3) == fs.normals.shape
    assert np.allclose(np.linalg.norm(fs.normals, axis=1), 1.0)
    # Outward on the egg: the normal points away from its centre.
    assert np.all(np.einsum("ij,ij->i", fs.normals, fs.points) > 0)
    assert fs.penalties.shape == (n,) and np.all((fs.penalties >= 0) & (fs.penalties <= 1))
    for builder in ["top-down", "agglomerative"]:
        h = fs.hierarchy(tp=10, builder=builder, levels=4, seed=0)
        per = h.nodes_per_level
        assert per[0] == n and per[-1] == 1 and h.levels == len(per)
        assert all(a >= b for a, b in zip(per, per[1:]))
        root = h.node(h.root)
        assert root["parent"] is None and sorted(root["units"]) == list(range(n))
        for l in range(1, h.levels):
            labels = h.labels(l)
            assert labels.shape == (n,)
            # Every unit is in exactly the level-l cell that lists it.
            for cell in h.level(l)[:5]:
                units = h.node(cell)["units"]
                assert len(set(labels[units])) == 1
        props = h.properties()
        assert props and all({"level", "cells", "similarity_ratio"} <= set(p) for p in props)
    with pytest.raises(dexgrasp.DexgraspError):
        fs.hierarchy(builder="sideways")
    # Paper E's density: candidates 0.15 r apart instead of C's r/2, several times the units.
    dense = dexgrasp.FingertipSpace.from_mesh(str(egg), points=6000, seed=2, subsample=0.15)
    assert len(dense) > 3 * n
    for bad in [0.0, -1.0, float("nan"), 5.0]:
        with pytest.raises(dexgrasp.DexgraspError):
            dexgrasp.FingertipSpace.from_mesh(str(egg), points=6000, subsample=bad)


def test_fingertip_space_from_a_point_cloud_estimates_outward_normals():
    rng = np.random.default_rng(0)
    p = rng.normal(size=(4000, 3))
    p = 0.04 * p / np.linalg.norm(p, axis=1, keepdims=True)
    fs = dexgrasp.FingertipSpace(p)
    assert len(fs) > 100
    radial = fs.points / np.linalg.norm(fs.points, axis=1, keepdims=True)
    assert np.mean(np.einsum("ij,ij->i", fs.normals, radial)) > 0.99
    with pytest.raises(dexgrasp.DexgraspError):
        dexgrasp.FingertipSpace(np.zeros((0, 3)))
    bad = p.copy()
    bad[7, 1] = np.nan
    with pytest.raises(dexgrasp.DexgraspError):
        dexgrasp.FingertipSpace(bad)
    with pytest.raises(dexgrasp.DexgraspError):
        dexgrasp.FingertipSpace(p[:, :2])
    with pytest.raises(dexgrasp.DexgraspError):
        dexgrasp.FingertipSpace(p, radius=-1.0)


def test_reachability_single_and_batched(planner, egg):
    grasps = planner.plan(str(egg), grasps=1, attempts=8, points=8000, seed=3)
    assert grasps
    g = grasps[0]
    assert g["retargeted"] is False, "re-targeting is off by default"
    assert g["fingers"] == ["thumb", "index", "middle"], "our Allegro grasps with thumb, index, middle"
    one = planner.reachability(g["contacts"], g["normals"])
    dof = len(dexgrasp.Hand(*HAND).dof_names)
    assert one["joints"].shape == (dof,) and np.isfinite(one["residual"])
    c, n = random_grasps(16, seed=4)
    c = np.concatenate([g["contacts"][None], 0.05 * c])
    n = np.concatenate([g["normals"][None], n])
    batch = planner.reachability(c, n)
    assert batch["residual"].shape == (17,) and batch["joints"].shape == (17, dof)
    assert batch["residual"][0] == one["residual"] and np.array_equal(batch["joints"][0], one["joints"])
    # The planned grasp is among the table's better answers for its contacts.
    assert one["residual"] <= np.median(batch["residual"][1:])
    with pytest.raises(dexgrasp.DexgraspError):
        planner.reachability(c[:, :2], n[:, :2])
    with pytest.raises(dexgrasp.DexgraspError):
        planner.reachability(c, n[:3])


def test_the_contact_code_is_chosen_by_name(egg):
    """`code="paper"` queries D Eq. 1's code (C's α and E-style bound by default); an unknown
    name is an error before any table is built."""
    with pytest.raises(dexgrasp.DexgraspError, match="oriented"):
        dexgrasp.HandPlanner(*HAND, samples=2000, cache=False, code="d-eq-1")
    paper = dexgrasp.HandPlanner(*HAND, samples=20000, cache=False, code="paper")
    oriented = dexgrasp.HandPlanner(*HAND, samples=20000, cache=False)
    c, n = random_grasps(8, seed=6)
    c = 0.04 * c
    rp, ro = paper.reachability(c, n), oriented.reachability(c, n)
    # The same table, two codes: different residuals (and answers) for the same contacts.
    assert np.all(np.isfinite(rp["residual"])) and np.all(np.isfinite(ro["residual"]))
    assert not np.allclose(rp["residual"], ro["residual"])
    g = paper.plan(str(egg), grasps=1, attempts=8, points=8000, seed=3)
    assert all(x["residual"] <= 0.15 + 1e-12 for x in g)


def test_plan_to_file_writes_resumes_and_records_broken_meshes(planner, egg, tmp_path):
    out = tmp_path / "db"
    dexgrasp.prepare_output(str(out), str(egg.parent))
    r = planner.plan_to_file(str(egg), str(out), grasps=1, attempts=4, points=5000, seed=5)
    assert r["status"] == "planned" and r["object"] == "egg" and r["error"] is None
    lines = [json.loads(x) for x in (out / "egg.jsonl").read_text().splitlines()]
    assert lines[0]["schema"] == dexgrasp.BATCH_SCHEMA and lines[-1]["done"]
    again = planner.plan_to_file(str(egg), str(out), grasps=1, attempts=4, points=5000, seed=5)
    assert again["status"] == "skipped"
    broken = tmp_path / "broken.obj"
    broken.write_text("v 0 0 0\nv nan 1 0\nf 1 2 3\n")
    b = planner.plan_to_file(str(broken), str(out), grasps=1, attempts=4, points=5000, seed=5)
    assert b["status"] == "failed" and b["error"]
    assert sorted(p.name for p in out.iterdir()) == ["broken.jsonl", "egg.jsonl"]
    assert dexgrasp.parse_shard("1/3") == (1, 3)
    for spec in ["3/2", "0/0", "x", "-1/2"]:
        with pytest.raises(dexgrasp.DexgraspError):
            dexgrasp.parse_shard(spec)
    assert dexgrasp.object_seed(5, "egg.obj") != dexgrasp.object_seed(5, "ball.obj")
    with pytest.raises(dexgrasp.DexgraspError):
        dexgrasp.prepare_output(str(egg), str(tmp_path))  # a file, not a folder


def states(n, rng, stable):
    """Synthetic grasp states: stable ones carry tangential loads their stiffness matches."""
    k = rng.uniform(0.5, 1.5, size=(n, 3))
    rest = 0.03 + 0.002 * rng.normal(size=(n, 3))
    ft = 0.4 * k + 0.05 * rng.normal(size=(n, 3)) if stable else rng.uniform(1.0, 2.0, size=(n, 3))
    fn = 2.0 * k + 0.1 * rng.normal(size=(n, 3))
    s = np.stack([fn, ft], axis=2).reshape(n, 6)
    return np.concatenate([k, rest, s], axis=1)


def test_stability_model_fits_assesses_regresses_and_round_trips(tmp_path):
    rng = np.random.default_rng(0)
    stable, unstable = states(400, rng, True), states(200, rng, False)
    model, roc = dexgrasp.StabilityModel.fit(stable, unstable, max_components=4, seed=1)
    assert roc["auc"] > 0.95 and roc["fpr"] <= 0.15 and roc["curve"].shape[1] == 3
    assert 1 <= model.components <= 4 and dexgrasp.STATE_DIM == 12
    fresh_stable, fresh_unstable = states(200, rng, True), states(200, rng, False)
    a, b = model.assess(fresh_stable), model.assess(fresh_unstable)
    assert a["stable"].mean() > 0.6 and b["stable"].mean() < 0.2
    assert np.array_equal(a["stable"], a["log_likelihood"] >= model.threshold)
    assert np.array_equal(a["within"], a["mahalanobis"] <= model.mahalanobis_threshold)
    k = model.adapt_stiffness(fresh_stable)
    assert k.shape == (200, 3)
    # The regression recovers the stiffness the loads imply (ft ≈ 0.4 K).
    assert np.corrcoef(k[:, 0], fresh_stable[:, 0])[0, 1] > 0.8
    path = tmp_path / "model.json"
    model.save(str(path))
    back = dexgrasp.StabilityModel.load(str(path))
    assert back.to_json() == model.to_json()
    assert np.array_equal(back.assess(fresh_stable)["log_likelihood"], a["log_likelihood"])
    assert len(model.target_rest(0)) == 3
    with pytest.raises(dexgrasp.DexgraspError):
        model.target_rest(99)
    with pytest.raises(dexgrasp.DexgraspError):
        model.assess(fresh_stable[:, :11])
    nan = fresh_stable.copy()
    nan[0, 4] = np.nan
    with pytest.raises(dexgrasp.DexgraspError):
        model.assess(nan)
    with pytest.raises(dexgrasp.DexgraspError):
        dexgrasp.StabilityModel.fit(stable[:10], unstable)
    with pytest.raises(dexgrasp.DexgraspError):
        dexgrasp.StabilityModel.fit(stable, unstable, fpr=1.5)
    with pytest.raises(dexgrasp.DexgraspError):
        dexgrasp.StabilityModel.from_json('{"format": "something else"}')


def test_stubs_describe_the_module():
    tree = ast.parse(STUBS.read_text())
    top = {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            top[node.name] = node
        elif isinstance(node, ast.AnnAssign):
            top[node.target.id] = node
    public = {name for name in dir(dexgrasp._dexgrasp) if not name.startswith("_")} | {"__version__"}
    assert public == set(top), f"stubs and module differ: {public ^ set(top)}"
    for name, node in top.items():
        if isinstance(node, ast.ClassDef) and name != "DexgraspError":
            cls = getattr(dexgrasp, name)
            members = {n for n in dir(cls) if not n.startswith("_")} | (
                {"__len__"} if hasattr(cls, "__len__") else set()
            )
            stubbed = {f.name for f in node.body if isinstance(f, ast.FunctionDef) and f.name != "__init__"}
            assert members == stubbed, f"{name}: {members ^ stubbed}"


def test_adapt_trial_runs_the_grasp_adapt_pipeline_deterministically():
    rivella = str(ROOT / "fixtures" / "objects" / "paper-d" / "rivella.obj")
    hand = dexgrasp.HandPlanner(*HAND, mu=0.8, samples=200000, cache=False)
    runs = [
        dexgrasp.adapt_trial(hand, rivella, scenario="fill", weight_g=24, train_trials=16, seed=0)
        for _ in range(2)
    ]
    r = runs[0]
    assert r["outcome"] in {"Survived", "Dropped", "LostContact", "PredictedUnstable"}
    assert r["object_mass_g"] == pytest.approx(24.0)
    assert r["held_weight_g"] >= 24.0 - 1e-9 and r["planned_runs"] == 16
    assert 1 <= r["holding_grasps"] <= r["accepted_runs"] <= 16
    assert 0.5 < r["auc"] <= 1.0 and isinstance(r["model"], dexgrasp.StabilityModel)
    s = r["series"]
    n = len(s["t"])
    assert n > 10 and s["states"].shape == (n, dexgrasp.STATE_DIM) and s["accel"].shape == (n, 3)
    assert np.all(np.diff(s["t"]) > 0) and np.all(np.isfinite(s["states"]))
    assert r["model"].assess(s["states"])["log_likelihood"].shape == (n,)
    # The same seed, the same trial.
    b = runs[1]
    assert b["outcome"] == r["outcome"] and b["end_time_s"] == r["end_time_s"]
    assert all(np.array_equal(s[k], b["series"][k], equal_nan=True) for k in s)
    # A given model is used as it is (no training).
    again = dexgrasp.adapt_trial(hand, rivella, weight_g=24, model=r["model"], seed=0, method="none")
    assert again["auc"] is None and again["model"].to_json() == r["model"].to_json()
    assert np.isnan(again["series"]["log_likelihood"]).sum() < len(again["series"]["t"])
    for bad in [dict(scenario="spin", weight_g=24), dict(weight_g=24, method="magic"), dict(), dict(weight_g=24, density=500.0),
                dict(scenario="shake", axis="diagonal", weight_g=24), dict(weight_g=-1.0), dict(weight_g=24, runs=0)]:
        with pytest.raises(dexgrasp.DexgraspError):
            dexgrasp.adapt_trial(hand, rivella, **bad)
