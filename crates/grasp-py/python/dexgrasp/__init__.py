"""dexgrasp: dexterous grasping (K. Hang, KTH 2016) in Rust.

Grasp quality batched over numpy arrays (`quality`, `critical_mu`), meshes and Paper B's
multilevel contact optimisation (`load_mesh`, `plan_mesh`), URDF hands (`Hand`), HFTS grasp planning with a hand on meshes (`HandPlanner`; `LearnedPlanner` with Paper D's
learned heuristic) and
Gaussian mixtures (`GaussianMixture`: EM with BIC selection, sampling, regression). Errors of
the toolkit raise `DexgraspError` (a `ValueError`) with the Rust message.
"""

from ._dexgrasp import (  # noqa: F401
    DexgraspError,
    GaussianMixture,
    Hand,
    HandPlanner,
    LearnedPlanner,
    __version__,
    critical_mu,
    load_mesh,
    plan_mesh,
    quality,
)

__all__ = [
    "DexgraspError",
    "GaussianMixture",
    "Hand",
    "HandPlanner",
    "LearnedPlanner",
    "critical_mu",
    "load_mesh",
    "plan_mesh",
    "quality",
]
