"""Shared fixtures of the Python tests."""

import numpy as np
import pytest


@pytest.fixture
def egg(tmp_path):
    """A 6 × 5 × 8 cm ellipsoid ("egg") as an OBJ in metres, outward-wound."""
    n, m = 24, 32
    verts, faces = [], []
    for i in range(n + 1):
        t = np.pi * i / n
        for j in range(m):
            p = 2 * np.pi * j / m
            verts.append((0.03 * np.sin(t) * np.cos(p), 0.025 * np.sin(t) * np.sin(p), 0.04 * np.cos(t)))
    for i in range(n):
        for j in range(m):
            a, b = i * m + j, i * m + (j + 1) % m
            c, d = a + m, b + m
            faces += [(a, c, b), (b, c, d)]
    obj = tmp_path / "egg.obj"
    obj.write_text(
        "".join(f"v {x} {y} {z}\n" for x, y, z in verts)
        + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in faces)
    )
    return obj
