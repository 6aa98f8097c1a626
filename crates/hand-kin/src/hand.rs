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
            tips.push(Fingertip {
                name: t.name.clone(),
                link,
                point: Point3::from(t.point),
                normal: n.normalize(),
                chain: kin.chain(link),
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
