//! The whole planning pipeline on a mesh for any `HandModel` (a `TableHand` in `grasp batch` and
//! the Python `HandPlanner`, a learned model in `manifold-learn`): sample the mesh, extract the fingertip space, build the hierarchy,
//! prepare the object with its mesh (so acceptance is exact) and search.

use super::TableHand;
use grasp_mesh::Mesh;
use hfts::hand::HandModel;
use hfts::planner::PlannerParams;
use hfts::search::{SearchOutcome, SearchParams, search};
use hfts::{
    Builder, FingertipHierarchy, FingertipSpace, HftsError, HierarchyParams, PointCloud, UnitParams,
};
use rand::SeedableRng;
use serde::{Deserialize, Serialize};

/// How [`TableHand::plan_on_mesh`] turns a mesh into the planner's input.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MeshPlan {
    /// Points sampled uniformly by area from the mesh (with the faces' normals).
    pub points: usize,
    /// Top-down partitioning threshold Tp of the hierarchy.
    pub tp: usize,
    /// Candidate spacing of the fingertip units as a fraction of the pad radius
    /// ([`UnitParams::subsample`]): 0.5 is paper C's subsampling; [`MeshPlan::PAPER_E_SUBSAMPLE`]
    /// keeps nearly every sampled point a candidate, as paper E's spaces do.
    pub subsample: f64,
    /// Seed of the sampling and of the hierarchy's clustering.
    pub seed: u64,
}

impl Default for MeshPlan {
    fn default() -> Self {
        Self {
            points: 30_000,
            tp: 10,
            subsample: 0.5,
            seed: 0,
        }
    }
}

impl MeshPlan {
    /// Paper E's density of fingertip units: E Eq. 1 makes every point of the cloud that passes
    /// the curvature test a unit, and E-fig13 reports 2,273–3,207 units on its bottles, jug and
    /// boxes. Candidates 0.15 r apart (2.1 mm for the BioTac's 14 mm) give 1,500–4,000 units on
    /// YCB scans of the same kinds of object from clouds of 20 points/cm² (7,000 on the
    /// pitcher), six to nine times as many as paper C's 0.5 r.
    pub const PAPER_E_SUBSAMPLE: f64 = 0.15;
}

impl TableHand {
    /// Plans on `mesh` (metres) with this hand: [`plan_on_mesh`] with the hand's pad radius.
    pub fn plan_on_mesh(
        &self,
        mesh: &Mesh,
        plan: &MeshPlan,
        params: PlannerParams,
        search_params: &SearchParams,
    ) -> Result<SearchOutcome<Vec<f32>>, HftsError> {
        plan_on_mesh(
            self,
            self.hand.desc.radius,
            mesh,
            plan,
            params,
            search_params,
        )
    }
}

/// The planner's input on a mesh: the seeded cloud, the fingertip space for pad radius
/// `radius`, its top-down hierarchy and the object prepared with the mesh by `hand`.
pub struct MeshInput<O> {
    /// Points sampled from the mesh with its faces' normals.
    pub cloud: PointCloud,
    /// The fingertip space.
    pub space: FingertipSpace,
    /// Its hierarchy.
    pub graph: FingertipHierarchy,
    /// The object as the hand needs it (acceptance judged on the exact mesh).
    pub object: O,
}

/// Prepares `mesh` (metres) for planning with `hand`: `plan.points` seeded samples, the
/// fingertip space for `radius`, the top-down hierarchy, the object prepared with the mesh.
pub fn prepare_mesh<H: HandModel>(
    hand: &H,
    radius: f64,
    mesh: &Mesh,
    plan: &MeshPlan,
) -> Result<MeshInput<H::Object>, HftsError> {
    if plan.points == 0 {
        return Err(HftsError::param("points", 0, "sample at least one point"));
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(plan.seed);
    let cloud = PointCloud::sample_mesh(mesh, plan.points, &mut rng)?;
    let space = FingertipSpace::extract(
        &cloud,
        &UnitParams {
            radius,
            subsample: plan.subsample,
            ..Default::default()
        },
    )?;
    let graph = FingertipHierarchy::build(
        &space,
        &HierarchyParams {
            builder: Builder::TopDown { tp: plan.tp },
            seed: plan.seed,
            ..Default::default()
        },
    )?;
    let object = hand.prepare_object(&cloud, Some(mesh))?;
    Ok(MeshInput {
        cloud,
        space,
        graph,
        object,
    })
}

/// The whole pipeline on a mesh for any hand model: [`prepare_mesh`], then
/// [`hfts::search::search`] with `params` and `search_params`.
pub fn plan_on_mesh<H: HandModel>(
    hand: &H,
    radius: f64,
    mesh: &Mesh,
    plan: &MeshPlan,
    params: PlannerParams,
    search_params: &SearchParams,
) -> Result<SearchOutcome<H::Config>, HftsError> {
    let input = prepare_mesh(hand, radius, mesh, plan)?;
    search(
        &input.space,
        &input.graph,
        hand,
        &input.object,
        params,
        search_params,
    )
}
