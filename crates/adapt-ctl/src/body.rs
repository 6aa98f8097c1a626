//! The object as a rigid body: mass, centre of mass and inertia integrated exactly over the
//! mesh's volume for a density, and a collision shape from a convex decomposition of the mesh
//! (V-HACD, as parry implements it).

use crate::error::positive;
use crate::{AdaptError, Vector3, to_glam, to_na};
use grasp_mesh::Mesh;
use rapier3d_f64::geometry::SharedShape;
use rapier3d_f64::math::Vector as GVector;
use rapier3d_f64::parry::mass_properties::MassProperties;
use rapier3d_f64::parry::query::PointQuery;
use rapier3d_f64::parry::shape::TriMesh;
use rapier3d_f64::parry::transformation::vhacd::VHACDParameters;
use serde::{Deserialize, Serialize};

/// How the collision shape approximates the mesh.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Collision {
    /// V-HACD convex decomposition at this voxel resolution (parry's default is 64).
    Decomposition {
        /// Voxels along the longest side.
        resolution: u32,
        /// Most convex parts kept.
        max_parts: u32,
    },
    /// One convex hull (exact for convex objects, fastest).
    ConvexHull,
}

impl Default for Collision {
    fn default() -> Self {
        Collision::Decomposition {
            resolution: 48,
            max_parts: 32,
        }
    }
}

/// How the mass is given.
#[derive(Clone, Copy)]
enum Mass {
    Density(f64),
    Total(f64),
}

/// A mesh made a rigid body.
#[derive(Clone)]
pub struct ObjectBody {
    name: String,
    /// Mass properties of the solid at the given density (object frame).
    props: MassProperties,
    volume: f64,
    density: f64,
    shape: SharedShape,
    parts: usize,
    surface: TriMesh,
}

impl std::fmt::Debug for ObjectBody {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ObjectBody")
            .field("name", &self.name)
            .field("mass", &self.mass())
            .field("volume", &self.volume)
            .field("parts", &self.parts)
            .finish()
    }
}

/// The lightest body accepted, kg.
pub const MIN_MASS: f64 = 1e-6;
/// The heaviest body accepted, kg.
pub const MAX_MASS: f64 = 1e4;

impl ObjectBody {
    /// The mesh (its input frame, metres) as a solid of `density` kg/m³. Errors: a
    /// non-positive density, a mesh without volume, a mass outside [`MIN_MASS`]…[`MAX_MASS`],
    /// a decomposition that yields no shape.
    pub fn from_mesh(mesh: &Mesh, density: f64, collision: Collision) -> Result<Self, AdaptError> {
        positive("density", density)?;
        Self::build(mesh, Mass::Density(density), collision)
    }

    /// The mesh as a solid of total mass `kg` (the density is the mass over the mesh's volume):
    /// e.g. an empty container of known weight. Errors as [`Self::from_mesh`], and a
    /// non-positive mass.
    pub fn with_mass(mesh: &Mesh, kg: f64, collision: Collision) -> Result<Self, AdaptError> {
        positive("mass", kg)?;
        Self::build(mesh, Mass::Total(kg), collision)
    }

    fn build(mesh: &Mesh, mass: Mass, collision: Collision) -> Result<Self, AdaptError> {
        let t = mesh.transform();
        let vertices: Vec<GVector> = mesh
            .vertices()
            .iter()
            .map(|v| to_glam(&t.to_input(v)))
            .collect();
        let faces: Vec<[u32; 3]> = mesh.faces().to_vec();
        if vertices.iter().any(|v| !v.is_finite()) {
            return Err(AdaptError::param(
                "mesh",
                mesh.name(),
                "has non-finite vertices",
            ));
        }
        let unit = MassProperties::from_trimesh(1.0, &vertices, &faces);
        let volume = unit.mass();
        let extent = mesh.transform().scale;
        if !(volume.is_finite() && volume > 1e-9 * extent.powi(3).max(1e-12)) {
            return Err(AdaptError::NoVolume {
                volume: volume.abs(),
            });
        }
        let density = match mass {
            Mass::Density(d) => d,
            Mass::Total(kg) => kg / volume,
        };
        let props = MassProperties::from_trimesh(density, &vertices, &faces);
        // A body the simulation can integrate: from a milligram to ten tonnes (beyond, the
        // mass underflows or overflows the physics engine's inverse mass and inertia).
        let kg = props.mass();
        if !(kg.is_finite() && (MIN_MASS..=MAX_MASS).contains(&kg)) {
            return Err(AdaptError::param(
                "mass",
                kg,
                "the body's mass must be between 1 mg and 10 t",
            ));
        }
        let (shape, parts) = match collision {
            Collision::ConvexHull => (
                SharedShape::convex_hull(&vertices)
                    .ok_or_else(|| AdaptError::NoVolume { volume })?,
                1,
            ),
            Collision::Decomposition {
                resolution,
                max_parts,
            } => {
                if resolution < 8 || max_parts == 0 {
                    return Err(AdaptError::param(
                        "collision",
                        format!("{resolution} voxels, {max_parts} parts"),
                        "needs ≥ 8 voxels and ≥ 1 part",
                    ));
                }
                let params = VHACDParameters {
                    resolution,
                    max_convex_hulls: max_parts,
                    ..Default::default()
                };
                let s = SharedShape::convex_decomposition_with_params(&vertices, &faces, &params);
                let parts = s.as_compound().map_or(1, |c| c.shapes().len());
                if parts == 0 {
                    return Err(AdaptError::NoVolume { volume });
                }
                (s, parts)
            }
        };
        let surface = TriMesh::new(vertices, faces).map_err(|_| {
            AdaptError::param(
                "mesh",
                mesh.name(),
                "is not a valid triangle mesh for parry",
            )
        })?;
        Ok(Self {
            name: mesh.name().to_string(),
            props,
            volume,
            density,
            shape,
            parts,
            surface,
        })
    }

    /// The mesh's name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Mass, kg.
    pub fn mass(&self) -> f64 {
        self.props.mass()
    }
    /// Volume, m³.
    pub fn volume(&self) -> f64 {
        self.volume
    }
    /// Density, kg/m³.
    pub fn density(&self) -> f64 {
        self.density
    }
    /// Centre of mass (object frame).
    pub fn centre_of_mass(&self) -> Vector3 {
        to_na(self.props.local_com)
    }
    /// Principal moments of inertia, kg m².
    pub fn principal_inertia(&self) -> Vector3 {
        to_na(self.props.principal_inertia())
    }
    /// Mass properties (object frame).
    pub fn mass_properties(&self) -> MassProperties {
        self.props
    }
    /// Convex parts of the collision shape.
    pub fn parts(&self) -> usize {
        self.parts
    }
    /// The collision shape.
    pub fn shape(&self) -> &SharedShape {
        &self.shape
    }
    /// The closest point of the exact surface to `p` (object frame).
    pub fn closest_surface_point(&self, p: &Vector3) -> Vector3 {
        let q = self.surface.project_local_point(to_glam(p), false);
        to_na(q.point)
    }
}
