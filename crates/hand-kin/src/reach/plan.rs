//! The whole planning pipeline on a mesh for a `TableHand`, the one `grasp batch` and the
//! Python `HandPlanner` run: sample the mesh, extract the fingertip space, build the hierarchy,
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
    /// Seed of the sampling and of the hierarchy's clustering.
    pub seed: u64,
}

impl Default for MeshPlan {
    fn default() -> Self {
        Self {
            points: 30_000,
            tp: 10,
            seed: 0,
        }
    }
}

impl TableHand {
    /// Plans on `mesh` (metres): `plan.points` seeded samples, the fingertip space for the
    /// hand's pad radius, the top-down hierarchy, the object prepared with the mesh (acceptance
    /// judged on its exact surface), then [`hfts::search::search`] with `params` and `search`.
    pub fn plan_on_mesh(
        &self,
        mesh: &Mesh,
        plan: &MeshPlan,
        params: PlannerParams,
        search_params: &SearchParams,
    ) -> Result<SearchOutcome<Vec<f32>>, HftsError> {
        if plan.points == 0 {
            return Err(HftsError::param("points", 0, "sample at least one point"));
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(plan.seed);
        let cloud = PointCloud::sample_mesh(mesh, plan.points, &mut rng)?;
        let space = FingertipSpace::extract(
            &cloud,
            &UnitParams {
                radius: self.hand.desc.radius,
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
        let object = self.prepare_object(&cloud, Some(mesh))?;
        search(&space, &graph, self, &object, params, search_params)
    }
}
