from typing import Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str
BATCH_SCHEMA: str
"""The schema of a grasp-database result file (`dexgrasp.batch.v1`)."""
TIMING_FIELDS: List[str]
"""Result-file fields that depend on the machine's speed (ignore them when comparing runs)."""
STATE_DIM: int
"""Length of a grasp state (K, L, S) of `StabilityModel`: 12."""

class DexgraspError(ValueError): ...

def quality(
    contacts: npt.NDArray[np.float64],
    normals: npt.NDArray[np.float64],
    com: Optional[npt.NDArray[np.float64]] = None,
    mu: float = 0.5,
    edges: int = 8,
    torque_scale: float = 1.0,
) -> Dict[str, np.ndarray]:
    """Qµ, Q̃µ, strict force closure and rank of G grasps.

    `contacts` and inward `normals` have shape (G, m, 3), `com` (G, 3). Returns arrays `q`,
    `q_signed` (float64), `force_closure` (bool), `rank` (uint32), each of length G.
    """

def critical_mu(
    contacts: npt.NDArray[np.float64],
    normals: npt.NDArray[np.float64],
    com: Optional[npt.NDArray[np.float64]] = None,
    step: float = 0.01,
    max: float = 1.0,
    edges: int = 8,
) -> npt.NDArray[np.float64]:
    """Least grid µ with strict force closure per grasp (nan when none up to `max`)."""

def sensitivity(
    contacts: npt.NDArray[np.float64],
    normals: npt.NDArray[np.float64],
    com: Optional[npt.NDArray[np.float64]] = None,
    mu: float = 0.6,
    a: float = 0.2,
    b: float = 1.0,
    n: int = 20,
    edges: int = 8,
    torque_scale: float = 1.0,
) -> Dict[str, npt.NDArray[np.float64]]:
    """Paper A's `q` (Qµ at `mu`), friction sensitivity `s` (Sⁿ_{a,b}) and score `phi` = Q/S
    of G grasps (arrays as in `quality`)."""

def load_mesh(
    path: str,
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.uint32], List[str]]:
    """Vertices (V, 3) in the file's frame and units, faces (F, 3) and the loader's warnings."""

def plan_mesh(
    path: str,
    contacts: int = 3,
    reach: float = 0.5,
    mu: float = 1.0,
    levels: int = 4,
    top_faces: int = 100,
    runs: int = 1,
    seed: int = 0,
) -> Dict[str, object]:
    """Paper B's multilevel optimisation: `contacts`/`normals` (m, 3), `faces`, `q`, `reach`, `theta`."""

class Hand:
    def __init__(self, urdf: str, description: str) -> None: ...
    @property
    def dof_names(self) -> List[str]: ...
    @property
    def limits(self) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    @property
    def fingertip_names(self) -> List[str]: ...
    def forward(self, q: List[float]) -> Dict[str, npt.NDArray[np.float64]]:
        """Every link's 4×4 pose in the hand's root frame."""
    def fingertips(
        self, q: List[float]
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Pad positions and outward pad normals, (n, 3) each."""
    def jacobian(self, q: List[float], tip: Union[int, str]) -> npt.NDArray[np.float64]:
        """d(pad position)/dq of fingertip `tip` (index or name), shape (3, dof)."""
    def normal_jacobian(self, q: List[float], tip: Union[int, str]) -> npt.NDArray[np.float64]:
        """d(outward pad normal)/dq of fingertip `tip`, shape (3, dof)."""

class FingertipSpace:
    """Paper E's fingertip space Φ: the units of a point cloud a fingertip of `radius` can touch."""
    def __init__(
        self,
        points: npt.NDArray[np.float64],
        normals: Optional[npt.NDArray[np.float64]] = None,
        radius: float = 0.014,
        criterion: str = "curvature",
        threshold: Optional[float] = None,
        normals_k: int = 16,
        sensor: Optional[Tuple[float, float, float]] = None,
        subsample: float = 0.5,
    ) -> None:
        """`points` (n, 3) with outward `normals` (n, 3); without normals they are estimated from
        `normals_k` neighbours, oriented outward or toward `sensor` (a single view's camera).
        Candidates are `subsample` radii apart (0.5: paper C's subsampling; 0.15: paper E's
        density, six to nine times the units)."""
    @staticmethod
    def from_mesh(
        path: str,
        points: int = 30000,
        radius: float = 0.014,
        criterion: str = "curvature",
        threshold: Optional[float] = None,
        seed: int = 0,
        subsample: float = 0.5,
    ) -> "FingertipSpace":
        """The space of `points` seeded samples of a mesh file (with the faces' normals),
        candidates `subsample` radii apart."""
    @property
    def points(self) -> npt.NDArray[np.float64]: ...
    @property
    def normals(self) -> npt.NDArray[np.float64]: ...
    @property
    def penalties(self) -> npt.NDArray[np.float64]:
        """E Eq. 2's penalty per unit."""
    @property
    def candidates(self) -> int: ...
    def hierarchy(
        self,
        tp: int = 10,
        builder: str = "top-down",
        levels: int = 4,
        seed: int = 0,
        eta: float = 1.0,
    ) -> "FingertipHierarchy":
        """G_Φ: E's top-down partitioning (threshold `tp`) or C's agglomerative clustering
        (`builder="agglomerative"`, cut into `levels` levels)."""
    def __len__(self) -> int: ...

class FingertipHierarchy:
    """The hierarchy G_Φ of a fingertip space, level 0 the units, the last level the root."""
    @property
    def levels(self) -> int: ...
    @property
    def nodes_per_level(self) -> List[int]: ...
    @property
    def root(self) -> int: ...
    def level(self, l: int) -> List[int]: ...
    def node(self, id: int) -> Dict[str, object]:
        """`level`, `parent`, `children`, `units`, `position`, `normal`, `penalty`, `neighbours`."""
    def labels(self, l: int) -> npt.NDArray[np.uint32]:
        """The level-`l` cell of every unit."""
    def properties(self) -> List[Dict[str, object]]:
        """E §3.1's requirements per level: `level`, `cells`, `similarity_ratio`, `spread_cv`, `connected`."""
    def __len__(self) -> int: ...

class HandPlanner:
    """A hand with its reachability table (cached in the user's cache folder unless `cache=False`),
    queried with `code`: "oriented" (distances and each normal's components in the contacts'
    triangle, complete under rigid motions; `grasp plan`'s default) or "paper" (D Eq. 1)."""
    def __init__(
        self,
        urdf: str,
        description: str,
        mu: float = 0.5,
        samples: int = 200000,
        seed: int = 0,
        cache: bool = True,
        table: Optional[str] = None,
        starts: int = 8,
        screen: int = 32,
        code: str = "oriented",
    ) -> None: ...
    def plan(
        self,
        mesh: str,
        grasps: int = 1,
        attempts: int = 24,
        max_residual: Optional[float] = None,
        points: int = 30000,
        seed: int = 0,
        close: bool = False,
        alpha: Optional[float] = None,
    ) -> List[Dict[str, object]]:
        """Accepted grasps (realised and judged on the true mesh): contacts, inward normals,
        pads (object frame), fingers (the fingertip realising each contact), joints (name →
        value), hand_pose (translation, rotation as a (w, x, y, z) quaternion: hand root →
        object frame), q, residual, position_errors, retargeted (the pads moved the contacts
        to where they touch: `contacts` are those). With `close`, each grasp is executed by
        closing the hand (paper C §4.4, `grasp plan --close`): `contacts` are where the closed
        fingers touch, within two fingertip sizes of the planned ones. `max_residual` and
        `alpha` default to the code's (0.4 and 0.2 for "oriented", 0.15 and 0.4 for "paper")."""
    def plan_to_file(
        self,
        mesh: str,
        out: str,
        grasps: int = 4,
        attempts: int = 24,
        max_residual: Optional[float] = None,
        points: int = 30000,
        tp: int = 10,
        seed: int = 0,
        budget_ms: Optional[int] = None,
        alpha: Optional[float] = None,
    ) -> Dict[str, object]:
        """Plans one object of a grasp database into `out/<stem>.jsonl` (what `grasp batch`
        writes; skipped when complete). `seed` is the database's base seed. Returns `object`,
        `file`, `status` ("planned"/"skipped"/"failed"), `accepted`, `attempts`, `error`,
        `elapsed_ms`."""
    def reachability(
        self, contacts: npt.NDArray[np.float64], normals: npt.NDArray[np.float64]
    ) -> Dict[str, npt.NDArray[np.float64]]:
        """`residual`, `adaptability` and stored `joints` for (m, 3) contacts and inward
        normals, or for a batch (G, m, 3)."""
    def __len__(self) -> int: ...

class GaussianMixture:
    """A full-covariance Gaussian mixture fitted by EM (Paper D's p(Θ | Ω))."""
    @staticmethod
    def fit(
        x: npt.NDArray[np.float64],
        components: Optional[int] = None,
        max_components: int = 10,
        patience: Optional[int] = 2,
        max_iter: int = 100,
        tol: float = 1e-3,
        reg_covar: float = 1e-6,
        seed: int = 0,
    ) -> "GaussianMixture":
        """EM on `x` (n, d): `components` components, or the least BIC over 1 … max_components."""
    @property
    def weights(self) -> npt.NDArray[np.float64]: ...
    @property
    def means(self) -> npt.NDArray[np.float64]: ...
    @property
    def covariances(self) -> npt.NDArray[np.float64]: ...
    def score_samples(self, x: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """ln p(x_i) per row."""
    def bic(self, x: npt.NDArray[np.float64]) -> float: ...
    def sample(self, n: int, seed: int = 0) -> npt.NDArray[np.float64]: ...
    def regress(
        self, a: npt.NDArray[np.float64], input: List[int]
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Conditional mean (m, d_out) and covariance (m, d_out, d_out) of the other coordinates."""
    def overlap_isotropic(self, c: List[float], variance: float) -> float: ...

class LearnedPlanner:
    """A hand planned with Paper D's learned reachability heuristic R (a `heuristic.json`)."""
    def __init__(self, urdf: str, description: str, heuristic: str, mu: float = 0.5) -> None: ...
    @staticmethod
    def bootstrap(
        urdf: str, description: str, samples: int = 20000, seed: int = 0, mu: float = 0.5
    ) -> "LearnedPlanner":
        """R trained on uniform self-collision-free configurations (D's generation 0)."""
    def save(self, path: str) -> None: ...
    def plan(
        self,
        mesh: str,
        grasps: int = 1,
        attempts: int = 24,
        max_residual: float = 0.15,
        points: int = 30000,
        seed: int = 0,
    ) -> List[Dict[str, object]]:
        """Accepted grasps, as `HandPlanner.plan` returns them."""
    def plan_to_file(
        self,
        mesh: str,
        out: str,
        grasps: int = 4,
        attempts: int = 24,
        max_residual: float = 0.15,
        points: int = 30000,
        tp: int = 10,
        seed: int = 0,
        budget_ms: Optional[int] = None,
    ) -> Dict[str, object]:
        """Plans one object of a grasp database into `out/<stem>.jsonl` (what `grasp batch`
        writes; skipped when complete). `seed` is the database's base seed. Returns `object`,
        `file`, `status` ("planned"/"skipped"/"failed"), `accepted`, `attempts`, `error`,
        `elapsed_ms`."""
    def reachability(
        self, contacts: npt.NDArray[np.float64], normals: npt.NDArray[np.float64]
    ) -> Dict[str, npt.NDArray[np.float64]]:
        """`residual`, `adaptability` and stored `joints` for (m, 3) contacts and inward
        normals, or for a batch (G, m, 3)."""

def list_objects(dir: str) -> List[str]:
    """The meshes (.obj, .stl, .ply) of a folder in file-name order (object i is in shard i mod n)."""

def prepare_output(out: str, objects: str) -> None:
    """Creates a database's output folder; raises when it is not writable or is `objects`."""

def parse_shard(spec: str) -> Tuple[int, int]:
    """`"i/n"` with 0 ≤ i < n as `(i, n)`; raises otherwise."""

def object_seed(base: int, file_name: str) -> int:
    """An object's seed in a database: the base seed mixed with its file name."""

class StabilityModel:
    """Paper E's stability model Θ over grasp states (n, 12): K (3), L (3, m), (f_n, f_t) × 3 (N)."""
    @staticmethod
    def fit(
        stable: npt.NDArray[np.float64],
        unstable: npt.NDArray[np.float64],
        max_components: int = 16,
        fpr: float = 0.15,
        holdout: float = 0.25,
        sigmas: float = 2.0,
        reg_covar: float = 0.02,
        seed: int = 0,
    ) -> Tuple["StabilityModel", Dict[str, object]]:
        """Θ and its ROC: `auc`, `threshold`, `fpr`, `tpr`, `positives`, `negatives`, `curve` (k, 3)."""
    @staticmethod
    def from_json(text: str) -> "StabilityModel": ...
    @staticmethod
    def load(path: str) -> "StabilityModel":
        """A model file, e.g. `grasp adapt`'s `model.json`."""
    def to_json(self) -> str: ...
    def save(self, path: str) -> None: ...
    @property
    def threshold(self) -> float: ...
    @property
    def mahalanobis_threshold(self) -> float: ...
    @property
    def components(self) -> int: ...
    def assess(self, states: npt.NDArray[np.float64]) -> Dict[str, np.ndarray]:
        """Per state: `log_likelihood`, `stable`, `nearest`, `mahalanobis`, `within` (adapt, else gait)."""
    def adapt_stiffness(self, states: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """E[K | L, S_t] per state, (n, 3)."""
    def target_rest(self, k: int) -> Tuple[float, float, float]:
        """Component k's rest lengths L* (m), where gaiting aims."""

def adapt_trial(
    planner: HandPlanner,
    mesh: str,
    scenario: str = "fill",
    weight_g: Optional[float] = None,
    density: Optional[float] = None,
    method: str = "hfts",
    axis: str = "horizontal",
    load_g: float = 20.0,
    model: Optional[StabilityModel] = None,
    train_trials: int = 48,
    runs: int = 16,
    seed: int = 0,
) -> Dict[str, object]:
    """One simulated trial of Paper E's adaptation (`grasp adapt`'s pipeline): plan grasps that
    hold, train Θ unless `model` is given, fill or shake. The verdict, `model`, `auc` and
    `series` (per 10 ms: `t`, `states` (n, 12), `log_likelihood`, `mahalanobis`, `stable`,
    `gaiting`, `added_mass`, `accel`, `offset`, `touching`). Friction is the planner's µ."""
