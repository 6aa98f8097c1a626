//! The kinematic tree of a hand read from URDF (urdf-rs): links, joints in topological order,
//! actuated degrees of freedom with mimic joints folded in, limits, and collision geometry.

use crate::HandError;
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// How a joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis, with limits.
    Revolute,
    /// Rotation about the axis, unlimited.
    Continuous,
    /// Translation along the axis.
    Prismatic,
    /// No motion.
    Fixed,
}

/// A joint of the tree.
#[derive(Debug, Clone)]
pub struct Joint {
    /// URDF name.
    pub name: String,
    /// Motion type.
    pub kind: JointKind,
    /// Parent link index.
    pub parent: usize,
    /// Child link index.
    pub child: usize,
    /// Pose of the joint frame in the parent link frame.
    pub origin: Isometry3<f64>,
    /// Unit axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// `value = multiplier · q[dof] + offset` for movable joints; `None` for fixed ones.
    pub drive: Option<Drive>,
}

/// Which actuated degree of freedom moves a joint, and how.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// Index into the hand's DOFs.
    pub dof: usize,
    /// Multiplier (1 for an actuated joint).
    pub multiplier: f64,
    /// Offset (0 for an actuated joint).
    pub offset: f64,
}

/// An actuated degree of freedom.
#[derive(Debug, Clone, PartialEq)]
pub struct Dof {
    /// The name of the joint it drives directly.
    pub name: String,
    /// Lower limit (−π for continuous joints).
    pub lower: f64,
    /// Upper limit (π for continuous joints).
    pub upper: f64,
}

/// A collision shape of a link, in the link frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Full side lengths.
    Box([f64; 3]),
    /// Radius and length along z.
    Cylinder(f64, f64),
    /// Radius and length of the segment along z.
    Capsule(f64, f64),
    /// Radius.
    Sphere(f64),
    /// A mesh file resolved on the search path, with its scale.
    Mesh(PathBuf, [f64; 3]),
}

/// A collision element: shape and its pose in the link frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Collision {
    /// Pose in the link frame.
    pub origin: Isometry3<f64>,
    /// The shape.
    pub shape: Shape,
}

/// A coupling the URDF lacks (e.g. the Barrett's proximal–distal coupling): `joint` follows
/// `leader` as `multiplier · leader + offset`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Coupling {
    /// The follower joint.
    pub joint: String,
    /// The leader joint.
    pub leader: String,
    /// Multiplier.
    pub multiplier: f64,
    /// Offset.
    #[serde(default)]
    pub offset: f64,
}

/// A hand's kinematic tree.
#[derive(Debug, Clone)]
pub struct Kinematics {
    /// The robot's name.
    pub(crate) name: String,
    /// Link names.
    pub(crate) links: Vec<String>,
    /// Joints, parents before children.
    pub(crate) joints: Vec<Joint>,
    /// Actuated DOFs.
    pub(crate) dofs: Vec<Dof>,
    /// Index of the root link.
    pub(crate) root: usize,
    /// For each link, the joint whose child it is.
    pub(crate) parent_joint: Vec<Option<usize>>,
    /// Collision elements per link.
    pub(crate) collisions: Vec<Vec<Collision>>,
    /// The URDF file.
    pub(crate) path: PathBuf,
}

/// Read access to the fields (their invariants are kept by the constructors).
impl Kinematics {
    /// The robot's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Link names.
    pub fn links(&self) -> &[String] {
        &self.links
    }

    /// Joints, parents before children.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// Actuated DOFs.
    pub fn dofs(&self) -> &[Dof] {
        &self.dofs
    }

    /// Index of the root link.
    pub fn root(&self) -> usize {
        self.root
    }

    /// For each link, the joint whose child it is.
    pub fn parent_joint(&self) -> &[Option<usize>] {
        &self.parent_joint
    }

    /// Collision elements per link.
    pub fn collisions(&self) -> &[Vec<Collision>] {
        &self.collisions
    }

    /// The URDF file.
    pub fn path(&self) -> &std::path::Path {
        &self.path
    }
}

/// The largest length a hand's URDF may state, in metres: origins' offsets and primitive
/// shapes' sizes. A hand (even on a whole robot's URDF) has none near it; values beyond it are
/// corrupt input, and left in they would overflow the forward kinematics or size the
/// samplings of shapes and workspaces beyond memory.
pub const MAX_EXTENT: f64 = 100.0;

/// The largest mesh scale factor accepted (a mesh authored in kilometres scaled to metres is
/// the extreme; the usual factors are 1 and 0.001).
pub const MAX_MESH_SCALE: f64 = 1e3;

fn finite3(v: &[f64; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn pose(path: &Path, element: &str, p: &urdf_rs::Pose) -> Result<Isometry3<f64>, HandError> {
    if !finite3(&p.xyz) || !finite3(&p.rpy) || p.xyz.iter().any(|x| x.abs() > MAX_EXTENT) {
        return Err(HandError::InvalidValue {
            path: path.to_path_buf(),
            element: element.to_string(),
            field: "origin",
            value: format!("xyz {:?} rpy {:?}", *p.xyz, *p.rpy),
        });
    }
    Ok(Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    ))
}

impl Kinematics {
    /// Reads a URDF; mesh URIs are resolved against `search` (for `package://name/…`, each
    /// search directory is tried as the package's parent and as the package itself) and the
    /// URDF's own folder. `couplings` add mimic rules the URDF lacks.
    pub fn load(
        path: &Path,
        search: &[PathBuf],
        couplings: &[Coupling],
    ) -> Result<Self, HandError> {
        let text = std::fs::read_to_string(path).map_err(|e| HandError::Io {
            path: path.to_path_buf(),
            error: e,
        })?;
        Self::from_str(&text, path, search, couplings)
    }

    /// Parses URDF text; `path` names it in errors and anchors relative mesh paths.
    pub fn from_str(
        text: &str,
        path: &Path,
        search: &[PathBuf],
        couplings: &[Coupling],
    ) -> Result<Self, HandError> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| HandError::Urdf {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        let p = path.to_path_buf();
        let mut link_index = HashMap::new();
        for (i, l) in robot.links.iter().enumerate() {
            if link_index.insert(l.name.clone(), i).is_some() {
                return Err(HandError::Duplicate {
                    path: p,
                    what: "link",
                    name: l.name.clone(),
                });
            }
        }
        if robot.links.is_empty() {
            return Err(HandError::NotATree {
                path: p,
                reason: "the URDF has no links".into(),
            });
        }
        let mut seen = HashMap::new();
        for j in &robot.joints {
            if seen.insert(j.name.clone(), ()).is_some() {
                return Err(HandError::Duplicate {
                    path: p,
                    what: "joint",
                    name: j.name.clone(),
                });
            }
        }
        let n = robot.links.len();
        let mut parent_of: Vec<Option<usize>> = vec![None; n];
        let mut raw = Vec::with_capacity(robot.joints.len());
        for j in &robot.joints {
            let find = |name: &str, role: &'static str| {
                link_index
                    .get(name)
                    .copied()
                    .ok_or_else(|| HandError::MissingLink {
                        path: p.clone(),
                        joint: j.name.clone(),
                        role,
                        link: name.to_string(),
                    })
            };
            let parent = find(&j.parent.link, "parent")?;
            let child = find(&j.child.link, "child")?;
            if parent == child {
                return Err(HandError::NotATree {
                    path: p,
                    reason: format!(
                        "joint `{}` connects link `{}` to itself",
                        j.name, j.child.link
                    ),
                });
            }
            if let Some(other) = parent_of[child] {
                return Err(HandError::NotATree {
                    path: p,
                    reason: format!(
                        "link `{}` is the child of joints `{}` and `{}`",
                        j.child.link, robot.joints[other].name, j.name
                    ),
                });
            }
            parent_of[child] = Some(raw.len());
            let (kind, origin, axis) = joint_geometry(&p, j)?;
            raw.push((j, kind, parent, child, origin, axis));
        }
        let (root, order) = topological_order(&p, &robot, &raw, &parent_of)?;
        let mimic = mimic_rules(&p, &raw, couplings)?;
        // DOFs: movable joints that follow nobody, in the URDF's order.
        let mut dofs = Vec::new();
        let mut dof_of: HashMap<String, usize> = HashMap::new();
        for (j, kind, ..) in &raw {
            if *kind != JointKind::Fixed && !mimic.contains_key(&j.name) {
                dof_of.insert(j.name.clone(), dofs.len());
                let (lo, hi) = if *kind == JointKind::Continuous {
                    (-std::f64::consts::PI, std::f64::consts::PI)
                } else {
                    (j.limit.lower, j.limit.upper)
                };
                dofs.push(Dof {
                    name: j.name.clone(),
                    lower: lo,
                    upper: hi,
                });
            }
        }
        // Resolve mimic chains to (dof, multiplier, offset).
        let resolve = |name: &str| -> Result<Drive, HandError> {
            let (mut mult, mut off) = (1.0f64, 0.0f64);
            let mut cur = name.to_string();
            for _ in 0..=mimic.len() {
                if let Some(&d) = dof_of.get(&cur) {
                    // A chain of large multipliers can overflow: the joint would move by ∞.
                    if !(mult.is_finite() && off.is_finite() && mult.abs() <= 1e6) {
                        return Err(HandError::Mimic {
                            path: p.clone(),
                            joint: name.to_string(),
                            leader: mimic[name].0.clone(),
                            reason: "the mimic chain's multiplier or offset overflows (|multiplier| over 10⁶)",
                        });
                    }
                    return Ok(Drive {
                        dof: d,
                        multiplier: mult,
                        offset: off,
                    });
                }
                let (leader, m, o) = &mimic[&cur];
                // value(cur) = m · value(leader) + o
                off += mult * o;
                mult *= m;
                cur = leader.clone();
            }
            Err(HandError::Mimic {
                path: p.clone(),
                joint: name.to_string(),
                leader: mimic[name].0.clone(),
                reason: "mimic joints form a cycle",
            })
        };
        let mut joints = Vec::with_capacity(order.len());
        let mut parent_joint = vec![None; n];
        for &ji in &order {
            let (j, kind, parent, child, origin, axis) = &raw[ji];
            let drive = if *kind == JointKind::Fixed {
                None
            } else {
                Some(resolve(&j.name)?)
            };
            parent_joint[*child] = Some(joints.len());
            joints.push(Joint {
                name: j.name.clone(),
                kind: *kind,
                parent: *parent,
                child: *child,
                origin: *origin,
                axis: *axis,
                drive,
            });
        }
        // Collision geometry.
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let mut collisions = Vec::with_capacity(n);
        for l in &robot.links {
            collisions.push(link_collisions(&p, l, &base, search)?);
        }
        Ok(Self {
            name: robot.name.clone(),
            links: robot.links.iter().map(|l| l.name.clone()).collect(),
            joints,
            dofs,
            root,
            parent_joint,
            collisions,
            path: p,
        })
    }

    /// Index of a link by name.
    pub fn link(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l == name)
    }

    /// Index of a DOF by (driving joint) name.
    pub fn dof(&self, name: &str) -> Option<usize> {
        self.dofs.iter().position(|d| d.name == name)
    }

    /// Number of actuated DOFs.
    pub fn dof_count(&self) -> usize {
        self.dofs.len()
    }

    /// The movable joints on the path from the root to `link`, root first.
    pub fn chain(&self, link: usize) -> Vec<usize> {
        let mut out = Vec::new();
        let mut l = link;
        while let Some(j) = self.parent_joint[l] {
            if self.joints[j].kind != JointKind::Fixed {
                out.push(j);
            }
            l = self.joints[j].parent;
        }
        out.reverse();
        out
    }

    /// A DOF vector from joint names → values (missing DOFs 0; naming a mimic follower or an
    /// unknown joint is an error).
    pub fn dofs_from_names(&self, values: &[(String, f64)]) -> Result<Vec<f64>, HandError> {
        let mut q = vec![0.0; self.dofs.len()];
        for (name, v) in values {
            if !v.is_finite() {
                return Err(HandError::BadJoints(format!(
                    "joint `{name}` = {v} is not finite"
                )));
            }
            match self.dof(name) {
                Some(d) => q[d] = *v,
                None => {
                    let why = if self.joints.iter().any(|j| &j.name == name) {
                        "is not actuated (fixed or following another joint)"
                    } else {
                        "does not exist"
                    };
                    return Err(HandError::BadJoints(format!("joint `{name}` {why}")));
                }
            }
        }
        Ok(q)
    }

    /// Value of every joint (fixed joints 0) for DOF vector `q`.
    pub fn joint_values(&self, q: &[f64]) -> Vec<f64> {
        self.joints
            .iter()
            .map(|j| j.drive.map_or(0.0, |d| d.multiplier * q[d.dof] + d.offset))
            .collect()
    }
}

/// Buffers for forward kinematics: one per thread.
#[derive(Debug, Clone)]
pub struct Workspace {
    /// Pose of every link in the root frame.
    pub links: Vec<Isometry3<f64>>,
    /// Joint frames (parent pose × origin) in the root frame, before the joint's own motion.
    pub frames: Vec<Isometry3<f64>>,
}

impl Kinematics {
    /// For joint `ji` after [`Kinematics::forward`]: its DOF, its multiplier, and the velocity
    /// of point `p` (root frame) per unit of joint motion; `None` for undriven joints.
    pub(crate) fn point_column(
        &self,
        ji: usize,
        ws: &Workspace,
        p: &Vector3<f64>,
    ) -> Option<(usize, f64, Vector3<f64>)> {
        let j = &self.joints[ji];
        let d = j.drive?;
        let frame = &ws.frames[ji];
        let a = frame.rotation * j.axis.into_inner();
        let col = match j.kind {
            JointKind::Prismatic => a,
            _ => a.cross(&(p - frame.translation.vector)),
        };
        Some((d.dof, d.multiplier, col))
    }

    /// For joint `ji` after [`Kinematics::forward`]: its DOF, its multiplier, and the rate of
    /// change of direction `n` (root frame) per unit of joint motion; `None` for undriven and
    /// prismatic joints (which do not turn directions).
    pub(crate) fn direction_column(
        &self,
        ji: usize,
        ws: &Workspace,
        n: &Vector3<f64>,
    ) -> Option<(usize, f64, Vector3<f64>)> {
        let j = &self.joints[ji];
        let d = j.drive?;
        if j.kind == JointKind::Prismatic {
            return None;
        }
        let a = ws.frames[ji].rotation * j.axis.into_inner();
        Some((d.dof, d.multiplier, a.cross(n)))
    }

    /// Buffers for [`Kinematics::forward`].
    pub fn workspace(&self) -> Workspace {
        Workspace {
            links: vec![Isometry3::identity(); self.links.len()],
            frames: vec![Isometry3::identity(); self.joints.len()],
        }
    }

    /// Forward kinematics of every link for DOF vector `q` (length [`Kinematics::dof_count`],
    /// finite values) into `ws` (from [`Kinematics::workspace`] of this model), allocation-free.
    pub fn forward(&self, q: &[f64], ws: &mut Workspace) -> Result<(), HandError> {
        if q.len() != self.dofs.len() {
            return Err(HandError::BadJoints(format!(
                "{}: {} joint values for {} DOFs",
                self.name,
                q.len(),
                self.dofs.len()
            )));
        }
        if let Some(i) = q.iter().position(|x| !x.is_finite()) {
            return Err(HandError::BadJoints(format!(
                "{}: DOF {} ({}) is {}",
                self.name, i, self.dofs[i].name, q[i]
            )));
        }
        if ws.links.len() != self.links.len() || ws.frames.len() != self.joints.len() {
            return Err(HandError::BadJoints(format!(
                "{}: a workspace for {} links and {} joints, not this model's {} and {}",
                self.name,
                ws.links.len(),
                ws.frames.len(),
                self.links.len(),
                self.joints.len()
            )));
        }
        self.forward_unchecked(q, ws);
        Ok(())
    }

    /// [`Kinematics::forward`] for callers that built `q` and `ws` for this model.
    pub(crate) fn forward_unchecked(&self, q: &[f64], ws: &mut Workspace) {
        debug_assert_eq!(q.len(), self.dofs.len());
        ws.links[self.root] = Isometry3::identity();
        for (ji, j) in self.joints.iter().enumerate() {
            let v = j.drive.map_or(0.0, |d| d.multiplier * q[d.dof] + d.offset);
            let frame = ws.links[j.parent] * j.origin;
            ws.frames[ji] = frame;
            let motion = match j.kind {
                JointKind::Fixed => Isometry3::identity(),
                JointKind::Revolute | JointKind::Continuous => Isometry3::from_parts(
                    Translation3::identity(),
                    UnitQuaternion::from_axis_angle(&j.axis, v),
                ),
                JointKind::Prismatic => Isometry3::from_parts(
                    Translation3::from(j.axis.into_inner() * v),
                    UnitQuaternion::identity(),
                ),
            };
            ws.links[j.child] = frame * motion;
        }
    }
}

/// A joint as parsed: its URDF element, kind, parent and child link, origin and unit axis.
type RawJoint<'a> = (
    &'a urdf_rs::Joint,
    JointKind,
    usize,
    usize,
    Isometry3<f64>,
    Unit<Vector3<f64>>,
);

/// A joint's kind, origin and unit axis.
type JointGeometry = (JointKind, Isometry3<f64>, Unit<Vector3<f64>>);

/// A joint's kind, origin and axis, with its limits checked.
fn joint_geometry(p: &Path, j: &urdf_rs::Joint) -> Result<JointGeometry, HandError> {
    let kind = match j.joint_type {
        urdf_rs::JointType::Revolute => JointKind::Revolute,
        urdf_rs::JointType::Continuous => JointKind::Continuous,
        urdf_rs::JointType::Prismatic => JointKind::Prismatic,
        urdf_rs::JointType::Fixed => JointKind::Fixed,
        ref other => {
            return Err(HandError::UnsupportedJoint {
                path: p.to_path_buf(),
                joint: j.name.clone(),
                kind: format!("{other:?}").to_lowercase(),
            });
        }
    };
    let origin = pose(p, &format!("joint `{}`", j.name), &j.origin)?;
    let a = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
    if kind != JointKind::Fixed && (!a.iter().all(|x| x.is_finite()) || a.norm() < 1e-12) {
        return Err(HandError::InvalidValue {
            path: p.to_path_buf(),
            element: format!("joint `{}`", j.name),
            field: "axis",
            value: format!("{:?}", *j.axis.xyz),
        });
    }
    let axis = Unit::new_normalize(if a.norm() < 1e-12 { Vector3::x() } else { a });
    let (lo, hi) = (j.limit.lower, j.limit.upper);
    let limited = kind == JointKind::Revolute || kind == JointKind::Prismatic;
    // Ranges beyond ±MAX_JOINT_RANGE are typos and overflow sampling (±1e308 makes the
    // width infinite).
    if limited
        && (!lo.is_finite()
            || !hi.is_finite()
            || lo > hi
            || !(hi - lo).is_finite()
            || lo.abs() > crate::MAX_JOINT_RANGE
            || hi.abs() > crate::MAX_JOINT_RANGE)
    {
        return Err(HandError::InvalidValue {
            path: p.to_path_buf(),
            element: format!("joint `{}`", j.name),
            field: "limit",
            value: format!("[{lo}, {hi}]"),
        });
    }
    // urdf-rs reads a missing <limit> as [0, 0]: a revolute or prismatic joint needs
    // one (URDF), and a silently locked joint is worse than an error.
    if limited && lo == 0.0 && hi == 0.0 {
        return Err(HandError::InvalidValue {
            path: p.to_path_buf(),
            element: format!("joint `{}`", j.name),
            field: "limit (missing, or [0, 0]: give the range, lock the joint in the \
                    description's `limits`, or make it fixed)",
            value: format!("[{lo}, {hi}]"),
        });
    }
    Ok((kind, origin, axis))
}

/// The joints in topological order (parents before children), checking that the links form one
/// tree: exactly one root and no cycles.
fn topological_order(
    p: &Path,
    robot: &urdf_rs::Robot,
    raw: &[RawJoint<'_>],
    parent_of: &[Option<usize>],
) -> Result<(usize, Vec<usize>), HandError> {
    let n = parent_of.len();
    // Exactly one root, no cycles: walk up from every link.
    let roots: Vec<usize> = (0..n).filter(|&l| parent_of[l].is_none()).collect();
    if roots.len() != 1 {
        return Err(HandError::NotATree {
            path: p.to_path_buf(),
            reason: if roots.is_empty() {
                "every link has a parent: the joints form a cycle".into()
            } else {
                format!(
                    "{} roots: {}",
                    roots.len(),
                    roots
                        .iter()
                        .map(|&r| format!("`{}`", robot.links[r].name))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            },
        });
    }
    let root = roots[0];
    // Topological order by depth-first from the root.
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (ji, r) in raw.iter().enumerate() {
        children[r.2].push(ji);
    }
    let mut order = Vec::with_capacity(raw.len());
    let mut stack = vec![root];
    let mut visited = vec![false; n];
    while let Some(l) = stack.pop() {
        if visited[l] {
            continue;
        }
        visited[l] = true;
        for &ji in children[l].iter().rev() {
            order.push(ji);
            stack.push(raw[ji].3);
        }
    }
    if let Some(l) = (0..n).find(|&l| !visited[l]) {
        return Err(HandError::NotATree {
            path: p.to_path_buf(),
            reason: format!(
                "link `{}` is on a cycle, unreachable from the root",
                robot.links[l].name
            ),
        });
    }
    Ok((root, order))
}

/// Mimic rules (follower → leader, multiplier, offset): the URDF's mimic tags, then the
/// description's couplings, each checked.
fn mimic_rules(
    p: &Path,
    raw: &[RawJoint<'_>],
    couplings: &[Coupling],
) -> Result<HashMap<String, (String, f64, f64)>, HandError> {
    // Mimic rules: URDF mimic tags, then the description's couplings.
    let mut mimic: HashMap<String, (String, f64, f64)> = HashMap::new();
    for r in raw {
        if let Some(m) = &r.0.mimic {
            let mult = m.multiplier.unwrap_or(1.0);
            let off = m.offset.unwrap_or(0.0);
            if !mult.is_finite() || !off.is_finite() {
                return Err(HandError::InvalidValue {
                    path: p.to_path_buf(),
                    element: format!("joint `{}`", r.0.name),
                    field: "mimic",
                    value: format!("multiplier {mult} offset {off}"),
                });
            }
            mimic.insert(r.0.name.clone(), (m.joint.clone(), mult, off));
        }
    }
    for c in couplings {
        mimic.insert(c.joint.clone(), (c.leader.clone(), c.multiplier, c.offset));
    }
    let joint_pos: HashMap<&str, usize> = raw
        .iter()
        .enumerate()
        .map(|(i, r)| (r.0.name.as_str(), i))
        .collect();
    for (f, (leader, mult, off)) in &mimic {
        let Some(&fi) = joint_pos.get(f.as_str()) else {
            return Err(HandError::Mimic {
                path: p.to_path_buf(),
                joint: f.clone(),
                leader: leader.clone(),
                reason: "the follower joint does not exist",
            });
        };
        let Some(&li) = joint_pos.get(leader.as_str()) else {
            return Err(HandError::Mimic {
                path: p.to_path_buf(),
                joint: f.clone(),
                leader: leader.clone(),
                reason: "the leader joint does not exist",
            });
        };
        if raw[li].1 == JointKind::Fixed || raw[fi].1 == JointKind::Fixed {
            return Err(HandError::Mimic {
                path: p.to_path_buf(),
                joint: f.clone(),
                leader: leader.clone(),
                reason: "a fixed joint cannot lead or follow",
            });
        }
        if !mult.is_finite() || !off.is_finite() {
            return Err(HandError::Mimic {
                path: p.to_path_buf(),
                joint: f.clone(),
                leader: leader.clone(),
                reason: "multiplier and offset must be finite",
            });
        }
    }
    Ok(mimic)
}

/// A link's collision elements, checked, mesh URIs resolved.
fn link_collisions(
    p: &Path,
    l: &urdf_rs::Link,
    base: &Path,
    search: &[PathBuf],
) -> Result<Vec<Collision>, HandError> {
    let mut v = Vec::new();
    for c in &l.collision {
        let origin = pose(p, &format!("link `{}` collision", l.name), &c.origin)?;
        let bad = |field: &'static str, value: String| HandError::InvalidValue {
            path: p.to_path_buf(),
            element: format!("link `{}` collision", l.name),
            field,
            value,
        };
        let pos = |x: f64| x.is_finite() && x > 0.0 && x <= MAX_EXTENT;
        let shape = match &c.geometry {
            urdf_rs::Geometry::Box { size } => {
                if !size.iter().all(|x| pos(*x)) {
                    return Err(bad("box size", format!("{:?}", **size)));
                }
                Shape::Box(**size)
            }
            urdf_rs::Geometry::Cylinder { radius, length } => {
                if !pos(*radius) || !pos(*length) {
                    return Err(bad("cylinder", format!("r {radius} l {length}")));
                }
                Shape::Cylinder(*radius, *length)
            }
            urdf_rs::Geometry::Capsule { radius, length } => {
                if !(pos(*radius) && length.is_finite() && (0.0..=MAX_EXTENT).contains(length)) {
                    return Err(bad("capsule", format!("r {radius} l {length}")));
                }
                Shape::Capsule(*radius, *length)
            }
            urdf_rs::Geometry::Sphere { radius } => {
                if !pos(*radius) {
                    return Err(bad("sphere radius", radius.to_string()));
                }
                Shape::Sphere(*radius)
            }
            urdf_rs::Geometry::Mesh { filename, scale } => {
                let s = scale.map(|s| *s).unwrap_or([1.0; 3]);
                if !s
                    .iter()
                    .all(|x| x.is_finite() && *x != 0.0 && x.abs() <= MAX_MESH_SCALE)
                {
                    return Err(bad("mesh scale", format!("{s:?}")));
                }
                Shape::Mesh(resolve_uri(p, &l.name, filename, base, search)?, s)
            }
        };
        v.push(Collision { origin, shape });
    }
    Ok(v)
}

/// Resolves a URDF mesh URI (`package://pkg/path`, `file://path`, relative or absolute path).
fn resolve_uri(
    urdf: &Path,
    link: &str,
    uri: &str,
    base: &Path,
    search: &[PathBuf],
) -> Result<PathBuf, HandError> {
    let mut tried = Vec::new();
    let mut candidates: Vec<PathBuf> = Vec::new();
    if let Some(rest) = uri.strip_prefix("package://") {
        let (pkg, rel) = rest.split_once('/').unwrap_or((rest, ""));
        let mut roots: Vec<PathBuf> = search.to_vec();
        roots.push(base.to_path_buf());
        // Walk up from the URDF: packages are usually ancestors of their URDFs.
        let mut up = base.to_path_buf();
        for _ in 0..4 {
            if let Some(parent) = up.parent() {
                up = parent.to_path_buf();
                roots.push(up.clone());
            }
        }
        for r in roots {
            candidates.push(r.join(pkg).join(rel));
            if r.file_name().and_then(|n| n.to_str()) == Some(pkg) {
                candidates.push(r.join(rel));
            }
        }
    } else if let Some(rest) = uri.strip_prefix("file://") {
        candidates.push(PathBuf::from(rest));
    } else {
        let pth = PathBuf::from(uri);
        if pth.is_absolute() {
            candidates.push(pth);
        } else {
            candidates.push(base.join(&pth));
            for s in search {
                candidates.push(s.join(&pth));
            }
        }
    }
    for c in candidates {
        if c.is_file() {
            return Ok(c);
        }
        tried.push(c.display().to_string());
    }
    Err(HandError::MissingMesh {
        path: urdf.to_path_buf(),
        link: link.to_string(),
        uri: uri.to_string(),
        looked: tried.join(", "),
    })
}
