//! A hand: kinematics plus its description (fingertips, radius, grasp fingers, couplings), with
//! forward kinematics, positional Jacobians and the adaptability of E Eq. 12.

use crate::HandError;
use crate::model::{Coupling, Kinematics, Workspace};
use nalgebra::{Matrix2, Point3, SMatrix, Vector3};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One fingertip in its link's frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FingertipSpec {
    /// A name (`thumb`, `index`, …).
    pub name: String,
    /// The link the fingertip belongs to.
    pub link: String,
    /// Contact point in the link frame.
    pub point: [f64; 3],
    /// Contact normal in the link frame, pointing out of the pad (toward the object).
    pub normal: [f64; 3],
    /// A round fingertip: its contact rolls over a spherical cap instead of staying at `point`
    /// (absent: a fixed pad, the thesis's model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub roll: Option<RollSpec>,
}

/// A round fingertip's cap ([`FingertipSpec::roll`]): a sphere of `radius` about
/// `point − radius · normal` (so `point` lies on it, facing `normal`), over the directions within
/// `angle` (radians) of `normal`. A surface whose inward normal `d` is within the cap is touched
/// at `centre + radius · d`, the point of the sphere facing it; beyond the cap, at the cap's edge
/// turned toward `d`. Our Allegro's 12 mm tip spheres, say: `(radius: 0.012, angle: 1.0)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RollSpec {
    /// The sphere's radius (metres, positive).
    pub radius: f64,
    /// Half-angle of the cap about the pad normal (radians, in [0, π/2]).
    pub angle: f64,
}

/// The hand description that sits beside a URDF (RON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Description {
    /// A name for reports.
    pub name: String,
    /// Every fingertip.
    pub fingertips: Vec<FingertipSpec>,
    /// Fingertip pad radius (metres).
    pub radius: f64,
    /// Fingertips a 3-finger grasp uses, by name, in the order of the planner's contacts.
    pub grasp: Vec<String>,
    /// The thumb, by name (it must be in `grasp`).
    pub thumb: String,
    /// Couplings the URDF lacks.
    #[serde(default)]
    pub couplings: Vec<Coupling>,
    /// Joint ranges that replace the URDF's (a DOF named by its joint; `lower == upper` locks
    /// it, e.g. a wrist that is not part of the hand).
    #[serde(default)]
    pub limits: Vec<LimitOverride>,
    /// Extra folders to resolve `package://` and relative mesh URIs.
    #[serde(default)]
    pub search: Vec<PathBuf>,
}

/// A joint range the description imposes over the URDF's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitOverride {
    /// The joint (an actuated DOF).
    pub joint: String,
    /// Lower limit.
    pub lower: f64,
    /// Upper limit.
    pub upper: f64,
}

impl Description {
    /// Reads a RON description.
    pub fn load(path: &Path) -> Result<Self, HandError> {
        let text = std::fs::read_to_string(path).map_err(|e| HandError::Io {
            path: path.to_path_buf(),
            error: e,
        })?;
        Self::from_ron(&text, path)
    }

    /// Parses RON text; `path` names it in errors. Unknown fields are errors (a typo such as
    /// `coupling:` for `couplings:` must not be ignored).
    pub fn from_ron(text: &str, path: &Path) -> Result<Self, HandError> {
        ron::from_str(text).map_err(|e| HandError::Description {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })
    }
}

/// A resolved fingertip.
#[derive(Debug, Clone, PartialEq)]
pub struct Fingertip {
    /// Name.
    pub name: String,
    /// Link index.
    pub link: usize,
    /// Point in the link frame.
    pub point: Point3<f64>,
    /// Unit normal in the link frame.
    pub normal: Vector3<f64>,
    /// Movable joints from the root to the link, root first.
    pub chain: Vec<usize>,
    /// A round fingertip's cap ([`RollSpec`]), resolved.
    pub roll: Option<Roll>,
}

/// A resolved [`RollSpec`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Roll {
    /// The sphere's centre in the link frame (`point − radius · normal`).
    pub centre: Point3<f64>,
    /// Radius.
    pub radius: f64,
    /// Half-angle of the cap.
    pub angle: f64,
    /// Its cosine.
    pub cos_angle: f64,
}

/// Where a fingertip touches a surface: the pad point and its normal in the link frame, and
/// whether the contact rolled freely (inside a round fingertip's cap, [`Fingertip::pad_toward`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PadPoint {
    /// Point in the link frame.
    pub point: Point3<f64>,
    /// Unit normal in the link frame.
    pub normal: Vector3<f64>,
    /// Inside a round fingertip's cap: the pad faces the requested direction exactly and moves
    /// with the sphere's centre.
    pub rolling: bool,
}

impl Fingertip {
    /// The point the fingertip is placed by: a round fingertip's sphere centre (fixed in the link
    /// however the contact rolls), else its pad point.
    pub fn anchor(&self) -> Point3<f64> {
        self.roll.as_ref().map_or(self.point, |r| r.centre)
    }

    /// Where [`Fingertip::anchor`] lies when the fingertip touches a contact at `position` with
    /// outward surface normal `normal`: the sphere's radius out along the normal for a round
    /// fingertip (inside its cap), the contact itself for a fixed pad.
    pub fn anchor_at(&self, position: &Vector3<f64>, normal: &Vector3<f64>) -> Vector3<f64> {
        match &self.roll {
            Some(r) => position + normal * r.radius,
            None => *position,
        }
    }

    /// The pad that touches a surface whose inward normal is `dir` (link frame, any length):
    /// the fixed pad without a [`Roll`]; with one, the point of the sphere facing `dir`, or the
    /// cap's edge turned toward `dir` when `dir` is beyond the cap (or degenerate: the nominal
    /// pad).
    pub fn pad_toward(&self, dir: &Vector3<f64>) -> PadPoint {
        let fixed = PadPoint {
            point: self.point,
            normal: self.normal,
            rolling: false,
        };
        let Some(r) = &self.roll else {
            return fixed;
        };
        let l = dir.norm();
        if !(l > 1e-12 && l.is_finite()) {
            return fixed;
        }
        let d = dir / l;
        let c = d.dot(&self.normal);
        let (normal, rolling) = if c >= r.cos_angle {
            (d, true)
        } else {
            // The cap's edge in the plane of the nominal normal and `d`.
            let side = d - self.normal * c;
            let s = side.norm();
            if s < 1e-12 {
                // `d` opposite the pad: no direction to turn toward.
                return fixed;
            }
            let (sa, ca) = r.angle.sin_cos();
            (self.normal * ca + side * (sa / s), false)
        };
        PadPoint {
            point: r.centre + normal * r.radius,
            normal,
            rolling,
        }
    }
}

/// A fingertip pose in the hand (root) frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TipPose {
    /// Position.
    pub position: Vector3<f64>,
    /// Unit pad normal.
    pub normal: Vector3<f64>,
}

/// The largest number of DOFs a hand may have (Jacobians are stack matrices 3 × `MAX_DOFS`).
pub const MAX_DOFS: usize = 32;

/// A positional Jacobian: 3 × `MAX_DOFS`, of which the first `dof_count` columns are used.
pub type Jacobian = SMatrix<f64, 3, MAX_DOFS>;

/// A hand model: URDF kinematics and its description. `Send + Sync`; evaluation is
/// allocation-free through a [`Workspace`].
#[derive(Debug, Clone)]
pub struct Hand {
    /// Kinematics.
    pub(crate) kin: Kinematics,
    /// The description.
    pub(crate) desc: Description,
    /// Fingertips, in the description's order.
    pub(crate) tips: Vec<Fingertip>,
    /// Indices into `tips` of the grasp fingertips, in order.
    pub(crate) grasp: Vec<usize>,
    /// Index into `tips` of the thumb.
    pub(crate) thumb: usize,
}

/// Read access to the fields (their invariants are kept by the constructors).
impl Hand {
    /// Kinematics.
    pub fn kin(&self) -> &Kinematics {
        &self.kin
    }

    /// The description.
    pub fn desc(&self) -> &Description {
        &self.desc
    }

    /// Fingertips, in the description's order.
    pub fn tips(&self) -> &[Fingertip] {
        &self.tips
    }

    /// Indices into `tips` of the grasp fingertips, in order.
    pub fn grasp(&self) -> &[usize] {
        &self.grasp
    }

    /// Index into `tips` of the thumb.
    pub fn thumb(&self) -> usize {
        self.thumb
    }
}

impl Hand {
    /// Loads a URDF and its description; the description's names must exist in the URDF.
    pub fn load(urdf: &Path, description: &Path) -> Result<Self, HandError> {
        let desc = Description::load(description)?;
        let base = description
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default();
        let search: Vec<PathBuf> = desc
            .search
            .iter()
            .map(|s| {
                if s.is_absolute() {
                    s.clone()
                } else {
                    base.join(s)
                }
            })
            .collect();
        let kin = Kinematics::load(urdf, &search, &desc.couplings)?;
        Self::new(kin, desc, description)
    }

    /// A hand from parsed parts; `description` names the description in errors.
    pub fn new(
        mut kin: Kinematics,
        desc: Description,
        description: &Path,
    ) -> Result<Self, HandError> {
        let bad = |reason: String| HandError::BadDescription {
            path: description.to_path_buf(),
            reason,
        };
        if kin.dofs.len() > MAX_DOFS {
            return Err(bad(format!(
                "the hand has {} DOFs; at most {MAX_DOFS} are supported",
                kin.dofs.len()
            )));
        }
        if !(desc.radius.is_finite() && desc.radius > 0.0) {
            return Err(bad(format!(
                "fingertip radius {} must be positive",
                desc.radius
            )));
        }
        let mut tips = Vec::new();
        for t in &desc.fingertips {
            let link = kin.link(&t.link).ok_or_else(|| {
                bad(format!(
                    "fingertip `{}` names link `{}`, which the URDF lacks",
                    t.name, t.link
                ))
            })?;
            let n = Vector3::from(t.normal);
            if !t.point.iter().chain(&t.normal).all(|x| x.is_finite()) || n.norm() < 1e-12 {
                return Err(bad(format!(
                    "fingertip `{}` has a non-finite point or a zero normal",
                    t.name
                )));
            }
            if tips.iter().any(|x: &Fingertip| x.name == t.name) {
                return Err(bad(format!("two fingertips are named `{}`", t.name)));
            }
            let normal = n.normalize();
            let point = Point3::from(t.point);
            let roll = match t.roll {
                None => None,
                Some(r) => {
                    if !(r.radius.is_finite()
                        && r.radius > 0.0
                        && r.radius <= 1.0
                        && r.angle.is_finite()
                        && (0.0..=std::f64::consts::FRAC_PI_2).contains(&r.angle))
                    {
                        return Err(bad(format!(
                            "fingertip `{}`: roll radius {} must be in (0, 1] m and angle {} in \
                             [0, π/2] rad",
                            t.name, r.radius, r.angle
                        )));
                    }
                    Some(Roll {
                        centre: point - normal * r.radius,
                        radius: r.radius,
                        angle: r.angle,
                        cos_angle: r.angle.cos(),
                    })
                }
            };
            tips.push(Fingertip {
                name: t.name.clone(),
                link,
                point,
                normal,
                chain: kin.chain(link),
                roll,
            });
        }
        let find = |name: &str| {
            tips.iter()
                .position(|t| t.name == name)
                .ok_or_else(|| bad(format!("`{name}` is not a fingertip of the description")))
        };
        let grasp = desc
            .grasp
            .iter()
            .map(|g| find(g))
            .collect::<Result<Vec<_>, _>>()?;
        if grasp.len() < 2 {
            return Err(bad("a grasp needs at least 2 fingertips".into()));
        }
        if let Some(k) = (1..grasp.len()).find(|&k| grasp[..k].contains(&grasp[k])) {
            return Err(bad(format!(
                "`{}` is named twice among the grasp fingertips",
                desc.grasp[k]
            )));
        }
        let thumb = find(&desc.thumb)?;
        if !grasp.contains(&thumb) {
            return Err(bad(format!(
                "the thumb `{}` is not among the grasp fingertips",
                desc.thumb
            )));
        }
        for c in &desc.couplings {
            for j in [&c.joint, &c.leader] {
                if !kin.joints.iter().any(|x| &x.name == j) {
                    return Err(bad(format!(
                        "coupling names joint `{j}`, which the URDF lacks"
                    )));
                }
            }
        }
        for l in &desc.limits {
            let d = kin.dof(&l.joint).ok_or_else(|| {
                bad(format!(
                    "limit names joint `{}`, which is not an actuated DOF of the URDF",
                    l.joint
                ))
            })?;
            // Revolute ranges beyond a few turns and prismatic ones beyond 100 m are typos (and
            // overflow sampling: ±1e308 makes the range's width infinite).
            if !(l.lower.is_finite()
                && l.upper.is_finite()
                && l.lower <= l.upper
                && (l.upper - l.lower).is_finite()
                && l.lower.abs() <= crate::MAX_JOINT_RANGE
                && l.upper.abs() <= crate::MAX_JOINT_RANGE)
            {
                return Err(bad(format!(
                    "limit of `{}`: [{}, {}] is not a finite range within ±{}",
                    l.joint,
                    l.lower,
                    l.upper,
                    crate::MAX_JOINT_RANGE
                )));
            }
            kin.dofs[d].lower = l.lower;
            kin.dofs[d].upper = l.upper;
        }
        Ok(Self {
            kin,
            desc,
            tips,
            grasp,
            thumb,
        })
    }

    /// Buffers for [`Hand::forward`] and friends.
    pub fn workspace(&self) -> Workspace {
        self.kin.workspace()
    }

    /// Number of DOFs.
    pub fn dof_count(&self) -> usize {
        self.kin.dofs.len()
    }

    /// Forward kinematics of every link for DOF vector `q` (length [`Hand::dof_count`], finite)
    /// into `ws` (from [`Hand::workspace`]).
    pub fn forward(&self, q: &[f64], ws: &mut Workspace) -> Result<(), HandError> {
        self.kin.forward(q, ws)
    }

    /// [`Hand::forward`] for callers that built `q` and `ws` for this hand.
    pub(crate) fn forward_unchecked(&self, q: &[f64], ws: &mut Workspace) {
        self.kin.forward_unchecked(q, ws);
    }

    /// Pose of fingertip `t` after [`Hand::forward`].
    pub fn tip(&self, t: usize, ws: &Workspace) -> TipPose {
        let tip = &self.tips[t];
        let pose = &ws.links[tip.link];
        TipPose {
            position: (pose * tip.point).coords,
            normal: pose.rotation * tip.normal,
        }
    }

    /// Pad of fingertip `t` after [`Hand::forward`] touching a surface whose inward normal is
    /// `dir` (root frame): [`Fingertip::pad_toward`] in the root frame ([`Hand::tip`] for a fixed
    /// pad).
    pub fn tip_toward(&self, t: usize, ws: &Workspace, dir: &Vector3<f64>) -> TipPose {
        let tip = &self.tips[t];
        let pose = &ws.links[tip.link];
        let pad = tip.pad_toward(&(pose.rotation.inverse() * dir));
        TipPose {
            position: (pose * pad.point).coords,
            normal: pose.rotation * pad.normal,
        }
    }

    /// Whether any grasp fingertip is round ([`RollSpec`]).
    pub fn rolls(&self) -> bool {
        self.grasp.iter().any(|&t| self.tips[t].roll.is_some())
    }

    /// Positional Jacobian of fingertip `t` (∂position/∂q, 3 × DOFs in the first columns) after
    /// [`Hand::forward`], mimic multipliers folded in.
    pub fn jacobian(&self, t: usize, ws: &Workspace, out: &mut Jacobian) {
        out.fill(0.0);
        let p = self.tip(t, ws).position;
        for &ji in &self.tips[t].chain {
            if let Some((dof, m, col)) = self.kin.point_column(ji, ws, &p) {
                for r in 0..3 {
                    out[(r, dof)] += m * col[r];
                }
            }
        }
    }

    /// Jacobian of fingertip `t`'s pad normal (∂normal/∂q: `a × n` for each revolute joint of
    /// its chain, 0 for prismatic ones) after [`Hand::forward`].
    pub fn normal_jacobian(&self, t: usize, ws: &Workspace, out: &mut Jacobian) {
        out.fill(0.0);
        let n = self.tip(t, ws).normal;
        for &ji in &self.tips[t].chain {
            if let Some((dof, m, col)) = self.kin.direction_column(ji, ws, &n) {
                for r in 0..3 {
                    out[(r, dof)] += m * col[r];
                }
            }
        }
    }

    /// E Eq. 12 for fingertips `tips` after [`Hand::forward`]: `Σ_f sqrt(det(J̄_f J̄_fᵀ))`, `J̄_f`
    /// the rows of the fingertip Jacobian in its tangent plane.
    pub fn adaptability(&self, tips: &[usize], ws: &Workspace) -> f64 {
        let mut j = Jacobian::zeros();
        let mut sum = 0.0;
        for &t in tips {
            self.jacobian(t, ws, &mut j);
            let n = self.tip(t, ws).normal;
            let helper = if n.x.abs() < 0.9 {
                Vector3::x()
            } else {
                Vector3::y()
            };
            let t1 = n.cross(&helper).normalize();
            let t2 = n.cross(&t1);
            let r1 = t1.transpose() * j;
            let r2 = t2.transpose() * j;
            let g = Matrix2::new(r1.dot(&r1), r1.dot(&r2), r2.dot(&r1), r2.dot(&r2));
            sum += g.determinant().max(0.0).sqrt();
        }
        sum
    }

    /// The DOF vector clamped into the joint limits.
    pub fn clamp(&self, q: &mut [f64]) {
        for (v, d) in q.iter_mut().zip(&self.kin.dofs) {
            *v = v.clamp(d.lower, d.upper);
        }
    }
}
