from typing import Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

__version__: str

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

class HandPlanner:
    """A hand with its reachability table (cached in the user's cache folder unless `cache=False`)."""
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
    ) -> None: ...
    def plan(
        self,
        mesh: str,
        grasps: int = 1,
        attempts: int = 24,
        max_residual: float = 0.15,
        points: int = 30000,
        seed: int = 0,
    ) -> List[Dict[str, object]]:
        """Accepted grasps (realised and judged on the true mesh): contacts, normals, pads,
        joints, hand_pose, q, residual, position_errors."""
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
