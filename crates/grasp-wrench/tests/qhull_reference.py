#!/usr/bin/env python3
"""Independent reference for grasp-wrench: Q̃ = min_j λ_j from scipy's Qhull.

Reads JSON lines {"points": [[w1..w6], ...]} on stdin, writes one JSON line per input:
{"q_signed": float | null, "facets": int}. null means Qhull refused the input (flat set).
Also usable for timing: `--time` prints the mean seconds per ConvexHull call on stderr.
"""
import json
import sys
import time

import numpy as np
from scipy.spatial import ConvexHull, QhullError


def main() -> None:
    timing = "--time" in sys.argv
    sets = [np.asarray(json.loads(line)["points"], dtype=float) for line in sys.stdin if line.strip()]
    out = []
    t0 = time.perf_counter()
    for pts in sets:
        try:
            hull = ConvexHull(pts)
            # equations: [normal, offset] with normal·x + offset <= 0 inside, |normal| = 1
            out.append({"q_signed": float(np.min(-hull.equations[:, -1])), "facets": int(len(hull.equations))})
        except (QhullError, ValueError):
            out.append({"q_signed": None, "facets": 0})
    elapsed = time.perf_counter() - t0
    if timing:
        print(json.dumps({"seconds_per_hull": elapsed / max(len(sets), 1), "count": len(sets)}), file=sys.stderr)
    for o in out:
        print(json.dumps(o))


if __name__ == "__main__":
    main()
