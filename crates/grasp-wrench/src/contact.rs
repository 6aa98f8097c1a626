//! Contacts and grasps (A §2.1): positions, inward normals, optional tangent bases.

use crate::{Point3, Vector3, WrenchError};
use serde::{Deserialize, Serialize};

/// A point contact on an object's surface.
///
/// `normal` points **into** the object (the direction in which a fingertip pushes). It need not
/// be unit length: wrench construction normalises it, and rejects a zero normal with
/// [`WrenchError::ZeroNormal`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Contact {
    /// Contact position.
    pub position: Point3,
    /// Inward normal.
    pub normal: Vector3,
    /// Optional tangent basis `(t1, t2)`; edge `j` of the linearised cone is
    /// `n + µ (cos(2πj/l) t1 + sin(2πj/l) t2)`. Without it [`tangent_basis`] is used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tangents: Option<[Vector3; 2]>,
}

impl Contact {
    /// A contact without an explicit tangent basis.
    pub fn new(position: Point3, normal: Vector3) -> Self {
        Self {
            position,
            normal,
            tangents: None,
        }
    }

    /// A contact with an explicit tangent basis.
    pub fn with_tangents(position: Point3, normal: Vector3, t1: Vector3, t2: Vector3) -> Self {
        Self {
            position,
            normal,
            tangents: Some([t1, t2]),
        }
    }
}

/// A grasp `g = (c_1..c_m, n_1..n_m, z)` (A §2.1): contacts and the object's centre of mass.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Grasp {
    /// The contacts.
    pub contacts: Vec<Contact>,
    /// Centre of mass `z`, the reference point of the torques.
    pub com: Point3,
}

impl Grasp {
    /// A grasp from contacts and a centre of mass.
    pub fn new(contacts: Vec<Contact>, com: Point3) -> Self {
        Self { contacts, com }
    }

    /// A grasp from parallel slices of positions and inward normals.
    pub fn from_points(positions: &[Point3], normals: &[Vector3], com: Point3) -> Self {
        let contacts = positions
            .iter()
            .zip(normals)
            .map(|(p, n)| Contact::new(*p, *n))
            .collect();
        Self { contacts, com }
    }

    /// Number of contacts `m`.
    pub fn len(&self) -> usize {
        self.contacts.len()
    }

    /// Whether the grasp has no contacts.
    pub fn is_empty(&self) -> bool {
        self.contacts.is_empty()
    }

    /// The same grasp translated by `t` (contacts and centre of mass).
    pub fn translated(&self, t: &Vector3) -> Self {
        let contacts = self
            .contacts
            .iter()
            .map(|c| Contact {
                position: c.position + t,
                ..*c
            })
            .collect();
        Self {
            contacts,
            com: self.com + t,
        }
    }
}

/// A deterministic orthonormal tangent basis `(t1, t2)` of the plane orthogonal to the unit
/// vector `n`, with `t1 × t2 = n`.
///
/// This is the branchless construction of Duff et al., "Building an Orthonormal Basis,
/// Revisited" (JCGT 2017). It switches convention on the sign of `n_z` and never produces a
/// degenerate basis; tools that must agree exactly should pass their own tangents instead.
pub fn tangent_basis(n: &Vector3) -> (Vector3, Vector3) {
    let sign = if n.z >= 0.0 { 1.0 } else { -1.0 };
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    let t1 = Vector3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let t2 = Vector3::new(b, sign + n.y * n.y * a, -n.y);
    (t1, t2)
}

/// A contact validated and brought into canonical form: unit normal and an orthonormal tangent
/// basis.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CanonicalContact {
    pub position: Vector3,
    pub normal: Vector3,
    pub t1: Vector3,
    pub t2: Vector3,
}

fn finite3(v: &Vector3) -> bool {
    v.x.is_finite() && v.y.is_finite() && v.z.is_finite()
}

impl CanonicalContact {
    pub(crate) fn new(index: usize, c: &Contact) -> Result<Self, WrenchError> {
        let position = c.position.coords;
        if !finite3(&position) {
            return Err(WrenchError::NonFinite {
                index,
                what: "position",
            });
        }
        let big = position.amax();
        if big > crate::wrench::MAX_COORD {
            return Err(WrenchError::OutOfRange {
                what: format!("contact {index} position"),
                value: big,
            });
        }
        if !finite3(&c.normal) {
            return Err(WrenchError::NonFinite {
                index,
                what: "normal",
            });
        }
        let len = c.normal.norm();
        let normal = if len.is_finite() {
            if !(len > 1e-12) {
                return Err(WrenchError::ZeroNormal { index });
            }
            c.normal / len
        } else {
            // Finite components whose squares overflow (~1e200): a direction all the same,
            // scaled by the largest component first (it used to be called "zero length").
            let scaled = c.normal / c.normal.amax();
            scaled / scaled.norm()
        };
        let (t1, t2) = match &c.tangents {
            None => tangent_basis(&normal),
            Some([a, b]) => {
                if !finite3(a) || !finite3(b) {
                    return Err(WrenchError::NonFinite {
                        index,
                        what: "tangent",
                    });
                }
                let tol = 1e-6;
                if (a.norm() - 1.0).abs() > tol
                    || (b.norm() - 1.0).abs() > tol
                    || a.dot(&normal).abs() > tol
                    || b.dot(&normal).abs() > tol
                    || a.dot(b).abs() > tol
                {
                    return Err(WrenchError::BadTangents { index });
                }
                // Re-orthonormalise exactly (Gram–Schmidt against n, then t1), keeping the
                // user's orientation of t2.
                let t1 = (a - normal * a.dot(&normal)).normalize();
                let t2 = b - normal * b.dot(&normal) - t1 * b.dot(&t1);
                (t1, t2.normalize())
            }
        };
        Ok(Self {
            position,
            normal,
            t1,
            t2,
        })
    }
}
