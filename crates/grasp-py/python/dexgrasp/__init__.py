"""dexgrasp: dexterous grasping (K. Hang, KTH 2016) in Rust.

Grasp quality batched over numpy arrays (`quality`, `critical_mu`, `sensitivity`), meshes and Paper B's
multilevel contact optimisation (`load_mesh`, `plan_mesh`), fingertip spaces and their
hierarchies (`FingertipSpace`, `FingertipHierarchy`), URDF hands with forward kinematics and
Jacobians (`Hand`), HFTS grasp planning with a hand on meshes and reachability queries
(`HandPlanner`; `LearnedPlanner` with Paper D's learned heuristic), grasp databases written
the way `grasp batch` writes them (`HandPlanner.plan_to_file`, `list_objects`,
`prepare_output`, `parse_shard`, `object_seed`; `examples/ray_database.py` spreads them over a
Ray cluster), Gaussian mixtures (`GaussianMixture`) and Paper E's in-hand adaptation
(`StabilityModel`: Θ's fit, assessment and stiffness regression; `adapt_trial`: one
simulated fill or shake trial). Errors of the toolkit raise `DexgraspError` (a
`ValueError`) with the Rust message.
"""

from ._dexgrasp import (  # noqa: F401
    BATCH_SCHEMA,
    STATE_DIM,
    TIMING_FIELDS,
    DexgraspError,
    FingertipHierarchy,
    FingertipSpace,
    GaussianMixture,
    Hand,
    HandPlanner,
    LearnedPlanner,
    StabilityModel,
    __version__,
    adapt_trial,
    critical_mu,
    list_objects,
    load_mesh,
    object_seed,
    parse_shard,
    plan_mesh,
    prepare_output,
    quality,
    sensitivity,
)

__all__ = [
    "BATCH_SCHEMA",
    "STATE_DIM",
    "TIMING_FIELDS",
    "DexgraspError",
    "FingertipHierarchy",
    "FingertipSpace",
    "GaussianMixture",
    "Hand",
    "HandPlanner",
    "LearnedPlanner",
    "StabilityModel",
    "adapt_trial",
    "critical_mu",
    "list_objects",
    "load_mesh",
    "object_seed",
    "parse_shard",
    "plan_mesh",
    "prepare_output",
    "quality",
    "sensitivity",
]
