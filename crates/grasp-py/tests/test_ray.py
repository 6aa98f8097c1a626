"""The Ray example plans the same database as sharded `grasp batch` runs.

Needs `ray` (`pip install ray`; the test skips without it unless DEXGRASP_REQUIRE_RAY=1, as CI
sets) and the `grasp` binary (GRASP_BIN, else target/release/grasp; test.sh builds it).
"""

import json
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

import dexgrasp

ROOT = pathlib.Path(__file__).resolve().parents[3]
ALLEGRO = ROOT / "fixtures" / "hands" / "allegro"
EXAMPLE = ROOT / "crates" / "grasp-py" / "examples" / "ray_database.py"
REQUIRE = os.environ.get("DEXGRASP_REQUIRE_RAY") == "1"


def need(what, ok):
    if not ok:
        if REQUIRE:
            pytest.fail(f"{what} (DEXGRASP_REQUIRE_RAY=1)")
        pytest.skip(what)


def grasp_bin():
    p = pathlib.Path(os.environ.get("GRASP_BIN", ROOT / "target" / "release" / "grasp"))
    need(f"the grasp binary is not at {p} (cargo build --release -p grasp-cli, or set GRASP_BIN)", p.is_file())
    return p


def content(path):
    """A result file's lines without the fields that depend on the machine's speed."""
    out = []
    for line in path.read_text().splitlines():
        v = json.loads(line)
        out.append({k: x for k, x in v.items() if k not in dexgrasp.TIMING_FIELDS})
    return out


OPTIONS = ["--grasps", "1", "--attempts", "4", "--points", "5000", "--samples", "20000", "--seed", "5", "--no-cache"]


def test_ray_database_equals_the_sharded_cli(tmp_path):
    try:
        import ray  # noqa: F401
    except ImportError:
        need("ray is not installed (pip install ray)", False)
    grasp = grasp_bin()
    objects = tmp_path / "objects"
    objects.mkdir()
    for name in ["ball.obj", "box.obj", "rivella.obj"]:
        shutil.copy(ROOT / "fixtures" / "objects" / "paper-d" / name, objects / name)
    (objects / "broken.obj").write_text("v 0 0 0\nv nan 1 0\nf 1 2 3\n")
    hand = ["--urdf", str(ALLEGRO / "allegro_right.urdf"), "--hand", str(ALLEGRO / "allegro_right.ron")]

    cli = tmp_path / "cli"
    codes = []
    for shard in ["0/2", "1/2"]:
        r = subprocess.run(
            [str(grasp), "batch", "--objects", str(objects), "--out", str(cli), "--shard", shard, *hand, *OPTIONS],
            capture_output=True,
            text=True,
        )
        codes.append(r.returncode)
        assert r.returncode in (0, 1), r.stderr
    assert sorted(codes) == [0, 1], "the shard holding the broken mesh reports it with status 1"

    db = tmp_path / "ray"
    run = [sys.executable, str(EXAMPLE), "--objects", str(objects), "--out", str(db), "--workers", "2", *hand, *OPTIONS]
    r = subprocess.run(run, capture_output=True, text=True, timeout=600)
    assert r.returncode == 1, f"one broken object: status 1\n{r.stderr}"
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["objects"] == 4 and summary["errors"] == 1 and summary["workers"] == 2
    assert summary["accepted"] >= 1 and summary["grasps_per_s_per_core"] > 0

    files = sorted(p.name for p in cli.glob("*.jsonl"))
    assert files == ["ball.jsonl", "box.jsonl", "broken.jsonl", "rivella.jsonl"]
    assert sorted(p.name for p in db.glob("*.jsonl")) == files
    assert not list(db.glob("*.partial")) and not list(cli.glob("*.partial"))
    for f in files:
        assert content(db / f) == content(cli / f), f"{f}: the Ray run and the sharded CLI differ"
    head = content(db / "ball.jsonl")[0]
    assert head["schema"] == dexgrasp.BATCH_SCHEMA and head["tool_version"] == dexgrasp.__version__
    assert head["seed"] == dexgrasp.object_seed(5, "ball.obj")
    assert "error" in content(db / "broken.jsonl")[-1]

    # A re-run skips the complete files and plans nothing.
    r = subprocess.run(run, capture_output=True, text=True, timeout=600)
    again = json.loads(r.stdout.strip().splitlines()[-1])
    assert again["skipped"] == 4 and again["accepted"] == 0, r.stderr


def test_ray_example_refuses_bad_input(tmp_path):
    try:
        import ray  # noqa: F401
    except ImportError:
        need("ray is not installed (pip install ray)", False)
    hand = ["--urdf", str(ALLEGRO / "allegro_right.urdf"), "--hand", str(ALLEGRO / "allegro_right.ron")]
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    objects = ROOT / "fixtures" / "objects"
    for args, says in [
        (["--objects", str(tmp_path / "missing"), "--out", str(tmp_path / "o")], "missing"),
        (["--objects", str(objects), "--out", str(blocker)], "output folder"),
        (["--objects", str(objects), "--out", str(objects)], "objects folder"),
    ]:
        r = subprocess.run([sys.executable, str(EXAMPLE), *args, *hand], capture_output=True, text=True, timeout=120)
        assert r.returncode == 2, r.stderr
        assert says in r.stderr, r.stderr
    with pytest.raises(dexgrasp.DexgraspError, match="shard"):
        dexgrasp.parse_shard("3/2")
