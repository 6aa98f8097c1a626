//! An independent check of accepted grasps, with machinery the acceptance test does not use:
//! forward kinematics by the `k` crate from the URDF, distances and inside/outside against the
//! true mesh by nearest-triangle projection (`hfts::scanner::Scene`, the sign from the nearest
//! triangle's plane), the hand's collision *meshes* sampled over their triangles
//! (`HandMeshes`, not the hulls the realiser and the acceptance test use), and force closure
//! by `grasp-wrench` at the true surface points under the pads with the true triangle normals.
//! The thresholds are the issue's: every pad within 2 mm of its contact and of the surface,
//! force-closed at µ = 0.5, no link deeper than 1 mm in the object, the grasp fingertips'
//! links no deeper than 3 mm.

use anyhow::{Context, Result, anyhow};
use grasp_mesh::Vector3;
use hand_kin::reach::TableHand;
use hand_kin::scene::HandMeshes;
use hfts::planner::PlanOutcome;
use hfts::scanner::Scene;
use std::path::Path;

pub const PAD_TOL: f64 = 0.002;
pub const BODY_TOL: f64 = 0.001;
pub const TIP_TOL: f64 = 0.003;
pub const MU: f64 = 0.5;

/// The checker of one hand.
pub struct Checker {
    chain: k::Chain<f64>,
    /// For each of k's movable joints, our joint index.
    order: Vec<usize>,
    /// For each grasp fingertip, the name of its link.
    tip_links: Vec<String>,
    /// Link-frame points on the hand's collision meshes, with their link.
    surface: Vec<(usize, Vector3)>,
}

impl Checker {
    pub fn new(th: &TableHand, urdf: &Path) -> Result<Self> {
        let chain = k::Chain::<f64>::from_urdf_file(urdf)
            .map_err(|e| anyhow!("k cannot read {}: {e}", urdf.display()))?;
        let kin = &th.hand.kin;
        let order = chain
            .iter_joints()
            .map(|j| {
                kin.joints
                    .iter()
                    .position(|o| o.name == j.name)
                    .with_context(|| format!("joint {} of k's chain not in ours", j.name))
            })
            .collect::<Result<Vec<_>>>()?;
        let tip_links = th
            .hand
            .grasp
            .iter()
            .map(|&t| kin.links[th.hand.tips[t].link].clone())
            .collect();
        let surface = HandMeshes::load(&th.hand, 24)?.surface_points(0.0015);
        Ok(Self {
            chain,
            order,
            tip_links,
            surface,
        })
    }

    /// `Ok(())` when the grasp passes, else the first failed check.
    pub fn check(
        &self,
        th: &TableHand,
        scene: &Scene,
        (centroid, extent): (Vector3, f64),
        o: &PlanOutcome<Vec<f32>>,
    ) -> Result<(), String> {
        let kin = &th.hand.kin;
        let q: Vec<f64> = o.realisation.config.iter().map(|&x| x as f64).collect();
        let pose = o.realisation.pose;
        let values = kin.joint_values(&q);
        let kq: Vec<f64> = self.order.iter().map(|&j| values[j]).collect();
        self.chain.set_joint_positions_clamped(&kq);
        self.chain.update_transforms();
        let frame_of = |link: &str| -> Option<k::nalgebra::Isometry3<f64>> {
            self.chain
                .iter()
                .find(|n| n.link().as_ref().is_some_and(|l| l.name == link))
                .and_then(|n| n.world_transform())
        };
        let signed = |p: &Vector3| -> Option<(f64, Vector3, Vector3)> {
            let (s, n) = scene.nearest_point(p)?;
            let d = (p - s).norm();
            Some((if (p - s).dot(&n) < 0.0 { -d } else { d }, s, n))
        };
        let mut contacts = Vec::new();
        for (k, &t) in th.hand.grasp.iter().enumerate() {
            let tip = &th.hand.tips[t];
            let w = frame_of(&self.tip_links[k])
                .ok_or_else(|| format!("k has no link {}", self.tip_links[k]))?;
            let pk = w * k::nalgebra::Point3::new(tip.point.x, tip.point.y, tip.point.z);
            let pad = (pose * nalgebra::Point3::new(pk.x, pk.y, pk.z)).coords;
            let off = (pad - o.contacts[k]).norm();
            if off > PAD_TOL {
                return Err(format!("pad {k} {:.1} mm off its contact", off * 1e3));
            }
            let (h, s, n) = signed(&pad).ok_or("no nearest triangle")?;
            if h.abs() > PAD_TOL {
                return Err(format!("pad {k} {:.1} mm off the surface", h.abs() * 1e3));
            }
            contacts.push(grasp_wrench::Contact::new(nalgebra::Point3::from(s), -n));
        }
        let g = grasp_wrench::Grasp::new(contacts, nalgebra::Point3::from(centroid));
        let qp = grasp_wrench::QualityParams {
            mu: MU,
            edges: 8,
            torque_scale: 1.0 / extent.max(1e-9),
        };
        match grasp_wrench::quality(&g, &qp) {
            Ok(q) if q > 0.0 => {}
            Ok(_) => return Err("not force-closed at the true surface".into()),
            Err(e) => return Err(format!("quality: {e}")),
        }
        // Link meshes against the true surface, placed by k's transforms.
        let frames: Vec<Option<k::nalgebra::Isometry3<f64>>> =
            kin.links.iter().map(|l| frame_of(l)).collect();
        let tip_ids: Vec<usize> = th
            .hand
            .grasp
            .iter()
            .map(|&t| th.hand.tips[t].link)
            .collect();
        let mut worst: Option<(f64, usize)> = None;
        for (l, p) in &self.surface {
            let Some(w) = &frames[*l] else { continue };
            let pk = w * k::nalgebra::Point3::new(p.x, p.y, p.z);
            let x = (pose * nalgebra::Point3::new(pk.x, pk.y, pk.z)).coords;
            if (x - centroid).norm() > extent {
                continue;
            }
            let Some((h, _, _)) = signed(&x) else {
                continue;
            };
            let depth = -h;
            let limit = if tip_ids.contains(l) {
                TIP_TOL
            } else {
                BODY_TOL
            };
            if depth > limit && worst.is_none_or(|(d, _)| depth - limit > d) {
                worst = Some((depth - limit, *l));
            }
        }
        if let Some((excess, l)) = worst {
            let limit = if tip_ids.contains(&l) {
                TIP_TOL
            } else {
                BODY_TOL
            };
            return Err(format!(
                "link {} {:.1} mm deep in the object (limit {:.0} mm)",
                kin.links[l],
                (excess + limit) * 1e3,
                limit * 1e3
            ));
        }
        Ok(())
    }
}
