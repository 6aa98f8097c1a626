//! An independent check of accepted grasps, with machinery the acceptance test does not use:
//! forward kinematics by the `k` crate from the URDF, distances and inside/outside against the
//! true mesh by nearest-triangle projection (`hfts::scanner::Scene`, the sign from the nearest
//! triangle's plane), the hand's collision *meshes* sampled over their triangles
//! (`HandMeshes`, not the hulls the realiser and the acceptance test use), and force closure
//! by `grasp-wrench` at the true surface points under the pads with the true triangle normals.
//! The thresholds are the issue's: every pad within 2 mm of its contact and of the surface,
//! force-closed at µ = 0.5, no link deeper than 1 mm in the object, the grasp fingertips'
//! links no deeper than 3 mm. Grasps executed by closing the hand (C §4.4) are checked with
//! their contacts anywhere on the hand's collision meshes instead of at the pads
//! ([`Touch::Anywhere`]), at the planner's µ.

use anyhow::{Context, Result, anyhow};
use grasp_mesh::Vector3;
use hand_kin::object::ObjectModel;
use hand_kin::reach::TableHand;
use hand_kin::scene::HandMeshes;
use hfts::planner::PlanOutcome;
use hfts::scanner::Scene;
use rayon::prelude::*;
use std::path::Path;

pub const PAD_TOL: f64 = 0.002;
pub const BODY_TOL: f64 = 0.001;
pub const TIP_TOL: f64 = 0.003;
pub const MU: f64 = 0.5;

/// The true object: its triangles (input units) and a nearest-triangle index.
pub struct Truth {
    pub scene: Scene,
    pub vertices: Vec<Vector3>,
    pub faces: Vec<[u32; 3]>,
    pub centroid: Vector3,
    /// Largest distance of a vertex from the centroid.
    pub radius: f64,
    /// The vertices' bounding box (least and greatest coordinates).
    pub lo: Vector3,
    pub hi: Vector3,
}

impl Truth {
    pub fn new(mesh: &grasp_mesh::Mesh) -> Result<Self> {
        let t = mesh.transform();
        let vertices: Vec<Vector3> = mesh.vertices().iter().map(|v| t.to_input(v)).collect();
        let centroid = vertices.iter().sum::<Vector3>() / vertices.len().max(1) as f64;
        let radius = vertices
            .iter()
            .map(|v| (v - centroid).norm())
            .fold(0.0, f64::max);
        let lo = vertices
            .iter()
            .fold(Vector3::repeat(f64::INFINITY), |a, v| a.inf(v));
        let hi = vertices
            .iter()
            .fold(Vector3::repeat(f64::NEG_INFINITY), |a, v| a.sup(v));
        Ok(Self {
            lo,
            hi,
            scene: Scene::new(mesh)?,
            faces: mesh.faces().to_vec(),
            vertices,
            centroid,
            radius,
        })
    }

    /// Whether `p` is inside by ray parity: crossings of three fixed rays with the triangles
    /// (Möller–Trumbore, brute force), the majority of the three parities. Independent of the
    /// nearest-triangle sign, which flips near sharp edges and spikes.
    fn inside_by_parity(&self, p: &Vector3) -> bool {
        let dirs = [
            Vector3::new(0.577, 0.577, 0.579).normalize(),
            Vector3::new(-0.71, 0.33, -0.62).normalize(),
            Vector3::new(0.21, -0.93, 0.30).normalize(),
        ];
        let votes = dirs
            .iter()
            .filter(|d| {
                let mut n = 0usize;
                for f in &self.faces {
                    let [a, b, c] = f.map(|i| self.vertices[i as usize]);
                    let (e1, e2) = (b - a, c - a);
                    let h = d.cross(&e2);
                    let det = e1.dot(&h);
                    if det.abs() < 1e-15 {
                        continue;
                    }
                    let s = p - a;
                    let u = s.dot(&h) / det;
                    if !(0.0..=1.0).contains(&u) {
                        continue;
                    }
                    let q = s.cross(&e1);
                    let v = d.dot(&q) / det;
                    if v < 0.0 || u + v > 1.0 {
                        continue;
                    }
                    if e2.dot(&q) / det > 0.0 {
                        n += 1;
                    }
                }
                n % 2 == 1
            })
            .count();
        votes >= 2
    }
}

/// Where a checked grasp's contacts must be on the hand.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Touch {
    /// Each at its fingertip's pad (the pad within 2 mm of the contact): the acceptance test's
    /// grasps.
    Pads,
    /// Each on the hand's surface, wherever the hand touches (within 2 mm of its collision
    /// meshes): grasps executed by closing the hand (C §4.4).
    Anywhere,
}

/// The checker of one hand.
pub struct Checker {
    /// k's chain. Its joint positions and transforms are state that `check_with` sets, so
    /// concurrent checks (the matrix checks the grasps of one hand's cells in parallel) each
    /// hold the lock while they pose it and read the frames: without it, one check read
    /// another's transforms (a pad reported 31 mm off its contact that the acceptance test, run
    /// again, placed on it).
    chain: std::sync::Mutex<k::Chain<f64>>,
    /// For each of k's movable joints, our joint index.
    order: Vec<usize>,
    /// Link-frame points on the hand's collision meshes, with their link.
    surface: Vec<(usize, Vector3)>,
}

impl Checker {
    pub fn new(th: &TableHand, urdf: &Path) -> Result<Self> {
        let chain = k::Chain::<f64>::from_urdf_file(urdf)
            .map_err(|e| anyhow!("k cannot read {}: {e}", urdf.display()))?;
        let kin = &th.hand().kin();
        let order = chain
            .iter_joints()
            .map(|j| {
                kin.joints()
                    .iter()
                    .position(|o| o.name == j.name)
                    .with_context(|| format!("joint {} of k's chain not in ours", j.name))
            })
            .collect::<Result<Vec<_>>>()?;
        let surface = HandMeshes::load(th.hand(), 24)?.surface_points(0.0015);
        Ok(Self {
            chain: std::sync::Mutex::new(chain),
            order,
            surface,
        })
    }

    /// k's frame (in the hand's base frame) of each of our links, in our link order, with k's
    /// movable joints at `kq`; read while this call holds the chain.
    fn link_frames(
        &self,
        th: &TableHand,
        kq: &[f64],
    ) -> Result<Vec<Option<k::nalgebra::Isometry3<f64>>>, String> {
        let chain = self
            .chain
            .lock()
            .map_err(|_| "k's chain: a check panicked while holding it".to_string())?;
        chain.set_joint_positions_unchecked(kq);
        chain.update_transforms();
        let frame_of = |link: &str| -> Option<k::nalgebra::Isometry3<f64>> {
            chain
                .iter()
                .find(|n| n.link().as_ref().is_some_and(|l| l.name == link))
                .and_then(|n| n.world_transform())
        };
        Ok(th
            .hand()
            .kin()
            .links()
            .iter()
            .map(|l| frame_of(l))
            .collect())
    }

    /// `Ok(())` when the grasp passes at friction `mu` with its contacts touched as `touch`
    /// says, else the first failed check.
    pub fn check_with(
        &self,
        th: &TableHand,
        truth: &Truth,
        o: &PlanOutcome<Vec<f32>>,
        object: &ObjectModel,
        mu: f64,
        touch: Touch,
    ) -> Result<(), String> {
        let (scene, centroid, extent) = (&truth.scene, truth.centroid, truth.radius);
        let kin = &th.hand().kin();
        let q: Vec<f64> = o.realisation.config.iter().map(|&x| x as f64).collect();
        let pose = o.realisation.pose;
        let values = kin.joint_values(&q);
        let kq: Vec<f64> = self.order.iter().map(|&j| values[j]).collect();
        // Unchecked: our descriptions may replace a URDF's placeholder limits (the Robotiq's
        // 0..π); the limits checked here are the description's.
        for (d, dof) in kin.dofs().iter().enumerate() {
            // The realised configuration is stored in f32: allow its rounding.
            if !(dof.lower - 1e-6..=dof.upper + 1e-6).contains(&q[d]) {
                return Err(format!(
                    "joint {} = {:.4} outside its limits",
                    dof.name, q[d]
                ));
            }
        }
        let frames = self.link_frames(th, &kq)?;
        let signed = |p: &Vector3| -> Option<(f64, Vector3, Vector3)> {
            let (s, n) = scene.nearest_point(p)?;
            let d = (p - s).norm();
            Some((if (p - s).dot(&n) < 0.0 { -d } else { d }, s, n))
        };
        // Link meshes placed by k's transforms.
        let placed = |l: usize, p: &Vector3| -> Option<Vector3> {
            let w = frames[l].as_ref()?;
            let pk = w * k::nalgebra::Point3::new(p.x, p.y, p.z);
            Some((pose * nalgebra::Point3::new(pk.x, pk.y, pk.z)).coords)
        };
        let mut contacts = Vec::new();
        if touch == Touch::Anywhere {
            for (k, c) in o.contacts.iter().enumerate() {
                let near = self
                    .surface
                    .iter()
                    .filter_map(|(l, p)| placed(*l, p))
                    .map(|x| (x - c).norm())
                    .fold(f64::INFINITY, f64::min);
                if near > PAD_TOL {
                    return Err(format!(
                        "contact {k} {:.1} mm from the hand's surface",
                        near * 1e3
                    ));
                }
                let (h, s, n) = signed(c).ok_or("no nearest triangle")?;
                if h.abs() > PAD_TOL {
                    return Err(format!(
                        "contact {k} {:.1} mm off the surface",
                        h.abs() * 1e3
                    ));
                }
                contacts.push(grasp_wrench::Contact::new(nalgebra::Point3::from(s), -n));
            }
        }
        for (k, &t) in th.hand().grasp().iter().enumerate() {
            if touch == Touch::Anywhere {
                break;
            }
            let tip = &th.hand().tips()[t];
            let w = frames[tip.link]
                .ok_or_else(|| format!("k has no link {}", kin.links()[tip.link]))?;
            // The pad: the fixed point, or on a round fingertip the point of its sphere facing
            // the contact (clamped to the cap), placed by k's transform.
            let to_world = |p: &nalgebra::Point3<f64>| {
                let pk = w * k::nalgebra::Point3::new(p.x, p.y, p.z);
                (pose * nalgebra::Point3::new(pk.x, pk.y, pk.z)).coords
            };
            let pad = match &tip.roll {
                None => to_world(&tip.point),
                Some(r) => {
                    let c = to_world(&r.centre);
                    let rot = pose.rotation
                        * nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                            w.rotation.w,
                            w.rotation.i,
                            w.rotation.j,
                            w.rotation.k,
                        ));
                    let local = tip.pad_toward(&(rot.inverse() * (o.contacts[k] - c)));
                    to_world(&local.point)
                }
            };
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
            mu,
            edges: 8,
            torque_scale: 1.0 / extent.max(1e-9),
        };
        match grasp_wrench::quality(&g, &qp) {
            Ok(q) if q > 0.0 => {}
            Ok(_) => return Err("not force-closed at the true surface".into()),
            Err(e) => return Err(format!("quality: {e}")),
        }
        // Link meshes against the true surface.
        let tip_ids: Vec<usize> = th
            .hand()
            .grasp()
            .iter()
            .map(|&t| th.hand().tips()[t].link)
            .collect();
        // Points deeper than their limit by the nearest-triangle sign, deepest first; each is
        // confirmed inside by ray parity before the grasp fails (the sign of the nearest
        // triangle's plane is wrong near sharp edges, thin parts and badly wound scans, which
        // flags hundreds of points outside; parity is brute force, a few tenths of a second for
        // a thousand points on a 16k-face scan).
        // The points in parallel (their nearest-triangle projections are most of a check's
        // time: 30.5 of its 35.5 % in a profile of the hands section, and C-fig6 checks its
        // grasps one after another), collected in their order: the same list as a loop.
        let mut flagged: Vec<(f64, usize, Vector3)> = self
            .surface
            .par_iter()
            .filter_map(|(l, p)| {
                let x = placed(*l, p)?;
                // Outside the object's bounding sphere or box, a point is outside the object:
                // no nearest triangle needed (and ray parity, which can count a crossing
                // through a scan's hole, is not asked about it).
                if (x - centroid).norm() > extent
                    || (0..3).any(|k| x[k] < truth.lo[k] || x[k] > truth.hi[k])
                {
                    return None;
                }
                let (h, _, _) = signed(&x)?;
                let limit = if tip_ids.contains(l) {
                    TIP_TOL
                } else {
                    BODY_TOL
                };
                (-h > limit).then_some((-h - limit, *l, x))
            })
            .collect();
        flagged.sort_by(|a, b| b.0.total_cmp(&a.0));
        for (excess, l, x) in &flagged {
            if !truth.inside_by_parity(x) {
                continue;
            }
            let limit = if tip_ids.contains(l) {
                TIP_TOL
            } else {
                BODY_TOL
            };
            return Err(format!(
                "link {} {:.1} mm deep in the object (limit {:.0} mm; the acceptance test's \
                 exact distance there: {:.1} mm)",
                kin.links()[*l],
                (excess + limit) * 1e3,
                limit * 1e3,
                object.distance(x).0 * 1e3
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hand_kin::Hand;
    use hand_kin::reach::TableParams;

    /// Checks run in parallel on one checker (the matrix does) each see their own pose: k's
    /// frames read by many threads at once, each at its own joint values, equal those read one
    /// call at a time.
    #[test]
    fn concurrent_checks_read_their_own_frames() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let urdf = root.join("fixtures/hands/allegro/allegro_right.urdf");
        let hand = Hand::load(
            &urdf,
            &root.join("fixtures/hands/allegro/allegro_right.ron"),
        )
        .unwrap();
        let th = TableHand::build(
            hand,
            &TableParams {
                samples: 200,
                ..Default::default()
            },
        )
        .unwrap();
        let checker = Checker::new(&th, &urdf).unwrap();
        let n = checker.order.len();
        let configs: Vec<Vec<f64>> = (0..64)
            .map(|c| {
                (0..n)
                    .map(|j| 0.02 * ((c * 7 + j * 3) % 40) as f64)
                    .collect()
            })
            .collect();
        let serial: Vec<_> = configs
            .iter()
            .map(|q| checker.link_frames(&th, q).unwrap())
            .collect();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(4)
            .build()
            .unwrap();
        for _ in 0..20 {
            let parallel: Vec<_> = pool.install(|| {
                configs
                    .par_iter()
                    .map(|q| checker.link_frames(&th, q).unwrap())
                    .collect()
            });
            assert_eq!(parallel, serial);
        }
    }
}
