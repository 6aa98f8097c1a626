//! Grasps as JSON records, one per line: the format of `grasp quality` and of grasp databases.
//!
//! `{"contacts": [[x,y,z],…], "normals": [[x,y,z],…], "com": [x,y,z], "tangents": [[t1, t2],
//! …]}` with inward normals; `com` defaults to the origin, `tangents` to grasp-wrench's
//! deterministic basis ([`crate::tangent_basis`]). Unknown fields are errors (a typo must not
//! silently drop a field).
//!
//! ```
//! use grasp_wrench::record::GraspRecord;
//! let g = GraspRecord::parse(
//!     r#"{"contacts": [[1,0,0],[-1,0,0]], "normals": [[-1,0,0],[1,0,0]]}"#,
//! )
//! .unwrap();
//! assert_eq!(g.contacts.len(), 2);
//! assert!(GraspRecord::parse(r#"{"contact": []}"#).is_err());
//! ```

use crate::{Contact, Grasp, Point3, Vector3, WrenchError};
use serde::{Deserialize, Serialize};

/// Most contacts a record may hold (a grasp of more is not a hand's).
pub const MAX_RECORD_CONTACTS: usize = 1024;

/// One grasp as written in a JSON line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraspRecord {
    /// Contact positions.
    pub contacts: Vec<[f64; 3]>,
    /// Inward contact normals, one per contact.
    pub normals: Vec<[f64; 3]>,
    /// Centre of mass (torque origin); the origin if absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub com: Option<[f64; 3]>,
    /// Tangent pairs, one per contact, if given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tangents: Option<Vec<[[f64; 3]; 2]>>,
}

impl GraspRecord {
    /// Reads one JSON record.
    pub fn from_json(line: &str) -> Result<Self, WrenchError> {
        serde_json::from_str(line).map_err(|e| WrenchError::BadRecord {
            reason: format!("not a grasp object: {e}"),
        })
    }

    /// The grasp: as many normals (and tangent pairs, if given) as contacts, at least one and
    /// at most [`MAX_RECORD_CONTACTS`] contacts. Values are checked when the grasp is evaluated
    /// (non-finite coordinates, zero normals are typed errors there).
    pub fn to_grasp(&self) -> Result<Grasp, WrenchError> {
        let n = self.contacts.len();
        if self.normals.len() != n {
            return Err(WrenchError::BadRecord {
                reason: format!("{n} contacts but {} normals", self.normals.len()),
            });
        }
        if let Some(t) = &self.tangents {
            if t.len() != n {
                return Err(WrenchError::BadRecord {
                    reason: format!("{n} contacts but {} tangent pairs", t.len()),
                });
            }
        }
        if n == 0 {
            return Err(WrenchError::NoContacts);
        }
        if n > MAX_RECORD_CONTACTS {
            return Err(WrenchError::BadRecord {
                reason: format!("{n} contacts: at most {MAX_RECORD_CONTACTS}"),
            });
        }
        let v = |a: [f64; 3]| Vector3::new(a[0], a[1], a[2]);
        let contacts = self
            .contacts
            .iter()
            .zip(&self.normals)
            .enumerate()
            .map(|(i, (c, nn))| {
                let mut contact = Contact::new(Point3::from(v(*c)), v(*nn));
                if let Some(t) = &self.tangents {
                    contact.tangents = Some([v(t[i][0]), v(t[i][1])]);
                }
                contact
            })
            .collect();
        Ok(Grasp::new(
            contacts,
            Point3::from(v(self.com.unwrap_or([0.0; 3]))),
        ))
    }

    /// [`GraspRecord::from_json`] then [`GraspRecord::to_grasp`].
    pub fn parse(line: &str) -> Result<Grasp, WrenchError> {
        Self::from_json(line)?.to_grasp()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_are_checked() {
        let ok = r#"{"contacts": [[1,0,0]], "normals": [[-1,0,0]], "com": [0,0,1]}"#;
        let g = GraspRecord::parse(ok).unwrap();
        assert_eq!(g.com, Point3::new(0.0, 0.0, 1.0));
        for bad in [
            r#"{"contacts": [[1,0,0]], "normals": []}"#,
            r#"{"contacts": [], "normals": []}"#,
            r#"{"contacts": [[1,0,0]], "normals": [[1,0,0]], "tangents": []}"#,
            r#"{"contacts": [[1,0,0]], "normals": [[1,0,0]], "coms": [0,0,0]}"#,
            r#"{"contacts": [[1,0]], "normals": [[1,0,0]]}"#,
            "not json",
            "",
        ] {
            assert!(GraspRecord::parse(bad).is_err(), "{bad}");
        }
    }
}
