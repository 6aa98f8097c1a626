#!/usr/bin/env python3
"""Plan a grasp database with Ray: one result file per object, the files `grasp batch` writes.

Each Ray actor holds one `dexgrasp.HandPlanner` (the hand and its reachability table, built or
read once per actor) and plans the objects Ray hands it, writing `OUT/<stem>.jsonl` (schema
`dexgrasp.batch.v1`). Objects are seeded by their file names and planning stops after
`--attempts` attempts, so the files are the same as those of `grasp batch` (sharded or not)
for the same options and seed, whatever the number of workers or threads — only the timing
fields (`dexgrasp.TIMING_FIELDS`) differ. Re-runs skip complete files and redo partial ones.

On this machine (Ray starts a local cluster of `--workers` CPUs):

    python3 ray_database.py --objects fixtures/objects --out /tmp/db \
        --urdf fixtures/hands/allegro/allegro_right.urdf \
        --hand fixtures/hands/allegro/allegro_right.ron --workers 2

On a cluster, the same command with `--address auto` (or `ray://head:10001`) from a node of
it; every node needs `pip install dexgrasp` and the same paths (a shared filesystem), and
`--table FILE` (from `grasp reach-table`) saves each actor the table's sampling.

The last line printed is a JSON summary: objects, grasps accepted, errors, wall time and
grasps per second per worker.
"""

import argparse
import json
import sys
import time

import ray

import dexgrasp


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--objects", required=True, help="folder of meshes (.obj, .stl, .ply; metres)")
    p.add_argument("--urdf", required=True, help="the hand's URDF")
    p.add_argument("--hand", required=True, help="its description (RON)")
    p.add_argument("--out", required=True, help="output folder: one <object>.jsonl per object")
    p.add_argument("--address", default=None, help="a running Ray cluster (`auto`, `ray://…`); default: start a local one")
    p.add_argument("--workers", type=int, default=2, help="planner actors (one CPU each by default)")
    p.add_argument("--threads", type=int, default=1, help="CPUs (rayon threads) per actor")
    p.add_argument("--table", default=None, help="a reachability table from `grasp reach-table`")
    p.add_argument("--samples", type=int, default=200_000, help="table samples when no --table is given")
    p.add_argument("--no-cache", action="store_true", help="sample the table in memory (no cache folder)")
    p.add_argument("--grasps", type=int, default=4, help="accepted grasps wanted per object")
    p.add_argument("--attempts", type=int, default=24, help="planning attempts per object at most")
    p.add_argument("--points", type=int, default=30_000, help="points sampled from each mesh")
    p.add_argument("--tp", type=int, default=10, help="top-down partitioning threshold Tp")
    p.add_argument("--mu", type=float, default=0.5, help="friction coefficient")
    p.add_argument("--code", choices=["oriented", "paper"], default="oriented", help="the contact code the table is queried with (as `grasp batch --code`)")
    p.add_argument("--alpha", type=float, default=None, help="α of θ = Q − αR (default: the code's, as `grasp batch`)")
    p.add_argument("--max-residual", type=float, default=None, help="largest reachability residual kept (default: the code's)")
    p.add_argument("--starts", type=int, default=8, help="stored configurations each realisation starts from")
    p.add_argument("--seed", type=int, default=0, help="base seed of the objects' planning")
    p.add_argument("--table-seed", type=int, default=0, help="seed of the table's sampling (as `grasp batch --table-seed`)")
    a = p.parse_args(argv)
    if a.workers < 1 or a.threads < 1:
        p.error("--workers and --threads must be at least 1")
    return a


@ray.remote
class Planner:
    """One hand with its table; plans objects into result files."""

    def __init__(self, a):
        self.a = a
        self.planner = dexgrasp.HandPlanner(
            a.urdf,
            a.hand,
            mu=a.mu,
            samples=a.samples,
            seed=a.table_seed,
            cache=not a.no_cache,
            table=a.table,
            starts=a.starts,
            code=a.code,
        )

    def plan(self, mesh):
        a = self.a
        return self.planner.plan_to_file(
            mesh,
            a.out,
            grasps=a.grasps,
            attempts=a.attempts,
            max_residual=a.max_residual,
            points=a.points,
            tp=a.tp,
            seed=a.seed,
            alpha=a.alpha,
        )


def run(a):
    # Bad input fails before any cluster work: unreadable folders, an unwritable output.
    objects = dexgrasp.list_objects(a.objects)
    dexgrasp.prepare_output(a.out, a.objects)
    if a.address is None:
        ray.init(num_cpus=a.workers * a.threads, include_dashboard=False, log_to_driver=False)
    else:
        ray.init(address=a.address, log_to_driver=False)
    t0 = time.perf_counter()
    env = {"env_vars": {"RAYON_NUM_THREADS": str(a.threads)}}
    actors = [
        Planner.options(num_cpus=a.threads, runtime_env=env).remote(a) for _ in range(a.workers)
    ]
    pool = ray.util.ActorPool(actors)
    rows = []
    for r in pool.map_unordered(lambda actor, mesh: actor.plan.remote(mesh), objects):
        rows.append(r)
        status = r["error"] if r["status"] == "failed" else r["status"]
        print(
            f"[{len(rows)}/{len(objects)}] {r['object']}: {r['accepted']} accepted in "
            f"{r['attempts']} attempts, {r['elapsed_ms']:.0f} ms ({status})",
            file=sys.stderr,
        )
    wall = time.perf_counter() - t0
    rows.sort(key=lambda r: r["object"])
    planned = [r for r in rows if r["status"] == "planned"]
    accepted = sum(r["accepted"] for r in planned)
    plan_s = sum(r["elapsed_ms"] for r in planned) / 1e3
    summary = {
        "objects": len(rows),
        "planned": len(planned),
        "skipped": sum(r["status"] == "skipped" for r in rows),
        "errors": sum(r["status"] == "failed" for r in rows),
        "accepted": accepted,
        "workers": a.workers,
        "threads_per_worker": a.threads,
        "wall_s": wall,
        "planning_s": plan_s,
        # Wall time includes each actor's table preparation: the figure a user pays.
        "grasps_per_s": accepted / wall if wall > 0 else 0.0,
        "grasps_per_s_per_core": accepted / wall / (a.workers * a.threads) if wall > 0 else 0.0,
    }
    print(f"{'object':<28} {'status':<8} {'accepted':>8} {'attempts':>8} {'ms':>9}", file=sys.stderr)
    for r in rows:
        print(
            f"{r['object']:<28} {r['status']:<8} {r['accepted']:>8} {r['attempts']:>8} {r['elapsed_ms']:>9.0f}",
            file=sys.stderr,
        )
    print(json.dumps(summary))
    ray.shutdown()
    return 1 if summary["errors"] else 0


if __name__ == "__main__":
    try:
        sys.exit(run(parse_args()))
    except dexgrasp.DexgraspError as e:
        print(f"ray_database: error: {e}", file=sys.stderr)
        sys.exit(2)
