//! Fingertip units (C Eq. 2, E Eq. 1) and their penalties (E Eq. 2).

use crate::normals::{LocalPca, tree};
use crate::{HftsError, PointCloud, Vector3};
use kiddo::SquaredEuclidean;
use serde::{Deserialize, Serialize};

/// Which points can hold a fingertip.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Criterion {
    /// Paper C Eq. 2: `Var(N_r(p)) < λ`. The thesis does not spell out `Var`; ours is the
    /// dimensionless sum of the out-of-plane spread and the normal spread about the candidate's
    /// own contact plane (the fingertip is placed orthogonal to `nᵢ`):
    /// `mean(((pⱼ − pᵢ)·nᵢ)²) / r² + mean(‖nⱼ − nᵢ‖²)`. On a sphere of radius ρ it is about
    /// `0.58 r²/ρ²`; across a right-angled edge it is about 1.
    Variance {
        /// λ.
        lambda: f64,
    },
    /// Paper E Eq. 1: `K(N_r(p)) ≤ κ` with `K` the surface variation `λ₀/(λ₀+λ₁+λ₂)` of the
    /// neighbourhood's covariance (PCL's curvature; about `r²/(24ρ²)` on a sphere of radius ρ).
    Curvature {
        /// κ.
        kappa: f64,
    },
}

impl Criterion {
    /// λ = 0.25: accepts a sphere of radius ≥ about 1.5 fingertip radii (0.58 r²/ρ² ≤ λ). The
    /// thesis gives no value.
    pub const VARIANCE: Criterion = Criterion::Variance { lambda: 0.25 };
    /// κ = 0.02: accepts a sphere of radius ≥ about 1.5 fingertip radii (r²/(24ρ²) ≤ κ), the
    /// same surfaces as [`Criterion::VARIANCE`]. The thesis gives no value.
    pub const CURVATURE: Criterion = Criterion::Curvature { kappa: 0.02 };

    /// `variance` or `curvature`.
    pub fn name(&self) -> &'static str {
        match self {
            Criterion::Variance { .. } => "variance",
            Criterion::Curvature { .. } => "curvature",
        }
    }

    /// λ or κ.
    pub fn threshold(&self) -> f64 {
        match *self {
            Criterion::Variance { lambda } => lambda,
            Criterion::Curvature { kappa } => kappa,
        }
    }
}

/// Parameters of fingertip-space extraction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UnitParams {
    /// Fingertip radius `r` (the cloud's units; 0.014 m for the BioTac of paper E).
    pub radius: f64,
    /// The acceptance criterion.
    pub criterion: Criterion,
    /// Candidate spacing as a fraction of `r`: the cloud is subsampled to this spacing before
    /// the units are judged (C §5.1 subsamples "in the scale of half of the fingertip unit
    /// size"; we read the size as the radius, so the default is 0.5).
    pub subsample: f64,
    /// Penalty elasticity γ of E Eq. 2, in 1/length; `None` means `2 / r`.
    pub gamma: Option<f64>,
    /// Fewest cloud points within `r` for a candidate to be judged at all.
    pub min_neighbours: usize,
    /// Our addition: reject candidates whose neighbourhood is one-sided — the tangential offset
    /// of its centroid exceeds this fraction of `r` (a full disc gives ≈ 0, a half disc 0.42).
    /// It removes the borders of partial views and holes, where the disc is not supported.
    /// `None` disables it.
    pub border: Option<f64>,
}

impl Default for UnitParams {
    fn default() -> Self {
        Self {
            radius: 0.014,
            criterion: Criterion::CURVATURE,
            subsample: 0.5,
            gamma: None,
            min_neighbours: 6,
            border: Some(0.25),
        }
    }
}

impl UnitParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), HftsError> {
        if !(self.radius.is_finite() && self.radius > 0.0) {
            return Err(HftsError::param("radius", self.radius, "must be positive"));
        }
        let t = self.criterion.threshold();
        if !(t.is_finite() && t > 0.0) {
            return Err(HftsError::param("threshold", t, "λ / κ must be positive"));
        }
        if !(self.subsample.is_finite() && self.subsample > 0.0 && self.subsample <= 2.0) {
            return Err(HftsError::param(
                "subsample",
                self.subsample,
                "must be in (0, 2] fingertip radii",
            ));
        }
        if let Some(g) = self.gamma
            && !(g.is_finite() && g > 0.0)
        {
            return Err(HftsError::param("gamma", g, "must be positive"));
        }
        if self.min_neighbours < 3 {
            return Err(HftsError::param(
                "min_neighbours",
                self.min_neighbours,
                "must be at least 3",
            ));
        }
        if let Some(b) = self.border
            && !(b.is_finite() && b > 0.0)
        {
            return Err(HftsError::param("border", b, "must be positive"));
        }
        Ok(())
    }
}

/// The fingertip space `Φ` of a cloud: units with outward normals and penalties.
#[derive(Debug, Clone)]
pub struct FingertipSpace {
    name: String,
    /// Unit positions.
    pub(crate) points: Vec<Vector3>,
    /// Unit outward normals.
    pub(crate) normals: Vec<Vector3>,
    /// E Eq. 2 penalties `wᵢ ∈ [0.5, 1]` (1 = far from rejected points).
    pub(crate) penalties: Vec<f64>,
    /// The criterion's value per unit.
    pub(crate) scores: Vec<f64>,
    /// Candidate points that were rejected.
    pub(crate) rejected: Vec<Vector3>,
    /// Candidates judged (after subsampling).
    pub(crate) candidates: usize,
    /// The parameters used.
    pub(crate) params: UnitParams,
    /// Centroid of the whole cloud (the centre of mass for grasp quality).
    pub(crate) centroid: Vector3,
    /// Largest distance of a cloud point from the centroid (the torque scale for quality).
    pub(crate) extent: f64,
}

/// Read access to the fields (their invariants are kept by the constructors).
impl FingertipSpace {
    /// Unit positions.
    pub fn points(&self) -> &[Vector3] {
        &self.points
    }

    /// Unit outward normals.
    pub fn normals(&self) -> &[Vector3] {
        &self.normals
    }

    /// E Eq. 2 penalties `wᵢ ∈ [0.5, 1]` (1 = far from rejected points).
    pub fn penalties(&self) -> &[f64] {
        &self.penalties
    }

    /// The criterion's value per unit.
    pub fn scores(&self) -> &[f64] {
        &self.scores
    }

    /// Candidate points that were rejected.
    pub fn rejected(&self) -> &[Vector3] {
        &self.rejected
    }

    /// Candidates judged (after subsampling).
    pub fn candidates(&self) -> usize {
        self.candidates
    }

    /// The parameters used.
    pub fn params(&self) -> &UnitParams {
        &self.params
    }

    /// Centroid of the whole cloud (the centre of mass for grasp quality).
    pub fn centroid(&self) -> Vector3 {
        self.centroid
    }

    /// Largest distance of a cloud point from the centroid (the torque scale for quality).
    pub fn extent(&self) -> f64 {
        self.extent
    }
}

impl FingertipSpace {
    /// Extracts the fingertip space of `cloud`, which must have normals (see
    /// [`crate::normals::estimate_normals`]).
    pub fn extract(cloud: &PointCloud, params: &UnitParams) -> Result<Self, HftsError> {
        params.validate()?;
        let normals = cloud.normals().ok_or_else(|| {
            HftsError::param("cloud", cloud.name(), "has no normals: estimate them first")
        })?;
        let pts = cloud.points();
        let r = params.radius;
        if pts.len() < params.min_neighbours {
            return Err(HftsError::TooFewPoints {
                what: cloud.name().to_string(),
                points: pts.len(),
                reason: "too few for fingertip units (each needs `min_neighbours` points within its radius: 6 by default); sample or scan more points",
            });
        }
        let (lo, hi) = crate::cloud::bounds(pts);
        let spread = LocalPca::of(pts, 0..pts.len()).map_or(0.0, |p| p.eigenvalues[1]);
        if (hi - lo).norm() <= 0.0 || spread <= 1e-18 * (hi - lo).norm_squared() {
            return Err(HftsError::Degenerate {
                what: cloud.name().to_string(),
                reason: "all points are on one line or at one spot",
            });
        }
        let cand = cloud.subsample(params.subsample * r)?;
        let t = tree(pts);
        let r2 = r * r;
        let mut out = Self {
            name: cloud.name().to_string(),
            points: Vec::new(),
            normals: Vec::new(),
            penalties: Vec::new(),
            scores: Vec::new(),
            rejected: Vec::new(),
            candidates: cand.len(),
            params: *params,
            centroid: cloud.centroid(),
            extent: 0.0,
        };
        out.extent = pts
            .iter()
            .map(|p| (p - out.centroid).norm())
            .fold(0.0, f64::max);
        let cn = cand.normals().expect("subsampling keeps normals");
        let mut idx: Vec<usize> = Vec::new();
        for (p, n) in cand.points().iter().zip(cn) {
            idx.clear();
            // The fingertip rests on one side of the surface: points whose normals face away
            // from the candidate's by more than 120° (the far side of a thin wall) are another
            // surface; points across a right-angled edge still count against the candidate.
            idx.extend(
                t.within_unsorted::<SquaredEuclidean>(&[p.x, p.y, p.z], r2)
                    .iter()
                    .map(|nb| nb.item as usize)
                    .filter(|&j| normals[j].dot(n) > FAR_SIDE_COS),
            );
            let score = judge(pts, normals, &idx, p, n, params);
            match score {
                Some(s) if s <= params.criterion.threshold() => {
                    out.points.push(*p);
                    out.normals.push(*n);
                    out.scores.push(s);
                }
                _ => out.rejected.push(*p),
            }
        }
        if out.points.is_empty() {
            return Err(HftsError::NoFingertipUnits {
                what: out.name,
                radius: r,
                criterion: params.criterion.name(),
                threshold: params.criterion.threshold(),
            });
        }
        let gamma = params.gamma.unwrap_or(2.0 / r);
        if out.rejected.is_empty() {
            out.penalties = vec![1.0; out.points.len()];
        } else {
            let rt = tree(&out.rejected);
            out.penalties = out
                .points
                .iter()
                .map(|p| {
                    let d = rt
                        .nearest_one::<SquaredEuclidean>(&[p.x, p.y, p.z])
                        .distance
                        .sqrt();
                    1.0 / (1.0 + (-gamma * d).exp())
                })
                .collect();
        }
        Ok(out)
    }

    /// The source cloud's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of units `|Φ|`.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Never true: extraction fails rather than return no units.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

/// Neighbours whose normal is more than 120° from the candidate's are on the far side of a thin
/// wall, not under the fingertip.
const FAR_SIDE_COS: f64 = -0.5;

/// The criterion's value for candidate `(p, n)` with its same-side cloud neighbours `idx`
/// (within `r`, normals less than 120° from `n`), or `None` when the neighbourhood is too
/// sparse or one-sided.
fn judge(
    pts: &[Vector3],
    normals: &[Vector3],
    idx: &[usize],
    p: &Vector3,
    n: &Vector3,
    params: &UnitParams,
) -> Option<f64> {
    if idx.len() < params.min_neighbours {
        return None;
    }
    let r = params.radius;
    if let Some(b) = params.border {
        let c = idx.iter().map(|&i| pts[i]).sum::<Vector3>() / idx.len() as f64;
        let d = c - p;
        let tangential = d - n * d.dot(n);
        if tangential.norm() > b * r {
            return None;
        }
    }
    match params.criterion {
        Criterion::Variance { .. } => {
            let k = idx.len() as f64;
            let (mut sd, mut sn) = (0.0, 0.0);
            for &i in idx {
                let off = (pts[i] - p).dot(n);
                sd += off * off;
                sn += (normals[i] - n).norm_squared();
            }
            Some(sd / k / (r * r) + sn / k)
        }
        Criterion::Curvature { .. } => {
            let pca = LocalPca::of(pts, idx.iter().copied())?;
            Some(pca.curvature())
        }
    }
}
