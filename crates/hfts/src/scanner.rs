//! A virtual depth scanner: a pinhole camera casting one ray per pixel at a mesh (parry's BVH),
//! with Gaussian noise along the view ray — C §5.4/5.5's noisy and partial views.

use crate::normals::{Orientation, estimate_normals};
use crate::{HftsError, PointCloud, Vector3};
use grasp_mesh::Mesh;
use grasp_wrench::sampling::task_rng;
use parry3d_f64::math::Vector as PVec;
use parry3d_f64::query::{Ray, RayCast};
use parry3d_f64::shape::TriMesh;
use rand::Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// A camera looking from `eye` at `target`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    /// Camera centre (the mesh's input frame).
    pub eye: [f64; 3],
    /// Point looked at.
    pub target: [f64; 3],
    /// Up hint (any vector not parallel to the view direction).
    pub up: [f64; 3],
}

impl Camera {
    /// A camera at distance `distance` from `target` in the direction of azimuth/elevation
    /// (radians, z up).
    pub fn orbit(target: Vector3, distance: f64, azimuth: f64, elevation: f64) -> Self {
        let d = Vector3::new(
            elevation.cos() * azimuth.cos(),
            elevation.cos() * azimuth.sin(),
            elevation.sin(),
        );
        let eye = target + d * distance;
        Self {
            eye: [eye.x, eye.y, eye.z],
            target: [target.x, target.y, target.z],
            up: [0.0, 0.0, 1.0],
        }
    }
}

/// Sensor parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ScanParams {
    /// Image width in pixels.
    pub width: usize,
    /// Image height in pixels.
    pub height: usize,
    /// Vertical field of view, radians.
    pub fov_y: f64,
    /// Standard deviation of the depth noise along the view ray (the cloud's units).
    pub noise: f64,
}

impl Default for ScanParams {
    fn default() -> Self {
        Self {
            width: 320,
            height: 240,
            fov_y: 0.75,
            noise: 0.0,
        }
    }
}

/// A mesh prepared for ray casting (in its input frame and units).
pub struct Scene {
    mesh: TriMesh,
    name: String,
}

impl Scene {
    /// Builds the BVH of `mesh` (its input frame).
    pub fn new(mesh: &Mesh) -> Result<Self, HftsError> {
        let t = mesh.transform();
        let verts: Vec<PVec> = mesh
            .vertices()
            .iter()
            .map(|v| {
                let p = t.to_input(v);
                PVec::new(p.x, p.y, p.z)
            })
            .collect();
        let tri =
            TriMesh::new(verts, mesh.faces().to_vec()).map_err(|_| HftsError::Degenerate {
                what: mesh.name().to_string(),
                reason: "the ray caster rejects the mesh (no usable triangles)",
            })?;
        Ok(Self {
            mesh: tri,
            name: mesh.name().to_string(),
        })
    }

    /// First hit of the ray `o + t d` (`d` unit): distance and the surface normal facing the
    /// ray's origin.
    pub fn cast(&self, o: &Vector3, d: &Vector3) -> Option<(f64, Vector3)> {
        let ray = Ray::new(PVec::new(o.x, o.y, o.z), PVec::new(d.x, d.y, d.z));
        self.mesh
            .cast_local_ray_and_get_normal(&ray, f64::MAX, false)
            .map(|h| {
                let mut n = Vector3::new(h.normal.x, h.normal.y, h.normal.z);
                if n.dot(d) > 0.0 {
                    n = -n;
                }
                (h.time_of_impact, n)
            })
    }

    /// The surface point nearest `p`: its distance from `p` and the outward normal of its
    /// triangle (the mesh's winding, outward for meshes loaded through `grasp-mesh`).
    pub fn nearest(&self, p: &Vector3) -> Option<(f64, Vector3)> {
        self.nearest_point(p).map(|(q, n)| ((q - p).norm(), n))
    }

    /// The surface point nearest `p` and the outward normal of its triangle.
    pub fn nearest_point(&self, p: &Vector3) -> Option<(Vector3, Vector3)> {
        use parry3d_f64::shape::CompositeShapeRef;
        let q = PVec::new(p.x, p.y, p.z);
        let (tri, proj, _) =
            CompositeShapeRef(&self.mesh).project_local_point_and_get_feature(q, f64::MAX)?;
        let t = self.mesh.triangle(tri);
        let n = (t.b - t.a).cross(t.c - t.a);
        let n = Vector3::new(n.x, n.y, n.z);
        Some((
            Vector3::new(proj.point.x, proj.point.y, proj.point.z),
            if n.norm() > 0.0 { n.normalize() } else { n },
        ))
    }

    /// One depth image as a point cloud (no normals; the sensor position is recorded so
    /// normals can be oriented toward it).
    pub fn scan<R: Rng + ?Sized>(
        &self,
        camera: &Camera,
        params: &ScanParams,
        rng: &mut R,
    ) -> Result<PointCloud, HftsError> {
        let (pts, _) = self.scan_points(camera, params, rng)?;
        Ok(PointCloud::new(format!("{} (scan)", self.name), pts, None)?
            .with_sensor(Vector3::from(camera.eye)))
    }

    /// The scanned points and the true surface normals at the hits (for checks).
    pub fn scan_points<R: Rng + ?Sized>(
        &self,
        camera: &Camera,
        params: &ScanParams,
        rng: &mut R,
    ) -> Result<(Vec<Vector3>, Vec<Vector3>), HftsError> {
        if params.width == 0 || params.height == 0 {
            return Err(HftsError::param(
                "resolution",
                format!("{}x{}", params.width, params.height),
                "must be positive",
            ));
        }
        if !(params.fov_y.is_finite() && params.fov_y > 0.0 && params.fov_y < 3.1) {
            return Err(HftsError::param("fov_y", params.fov_y, "must be in (0, π)"));
        }
        if !(params.noise.is_finite() && params.noise >= 0.0) {
            return Err(HftsError::param("noise", params.noise, "must be ≥ 0"));
        }
        let eye = Vector3::from(camera.eye);
        let fwd = Vector3::from(camera.target) - eye;
        if fwd.norm() <= 0.0
            || !camera
                .eye
                .iter()
                .chain(&camera.target)
                .all(|x| x.is_finite())
        {
            return Err(HftsError::param(
                "camera",
                format!("{:?}", camera.eye),
                "eye and target must be finite and distinct",
            ));
        }
        let fwd = fwd.normalize();
        let right = fwd.cross(&Vector3::from(camera.up));
        if right.norm() < 1e-9 {
            return Err(HftsError::param(
                "camera",
                format!("{:?}", camera.up),
                "up is parallel to the view direction",
            ));
        }
        let right = right.normalize();
        let up = right.cross(&fwd);
        let th = (params.fov_y / 2.0).tan();
        let aspect = params.width as f64 / params.height as f64;
        let noise = Normal::new(0.0, params.noise.max(f64::MIN_POSITIVE))
            .map_err(|_| HftsError::param("noise", params.noise, "invalid"))?;
        let mut pts = Vec::new();
        let mut normals = Vec::new();
        for j in 0..params.height {
            for i in 0..params.width {
                let x = ((i as f64 + 0.5) / params.width as f64 * 2.0 - 1.0) * th * aspect;
                let y = (1.0 - (j as f64 + 0.5) / params.height as f64 * 2.0) * th;
                let d = (fwd + right * x + up * y).normalize();
                if let Some((t, n)) = self.cast(&eye, &d) {
                    let e = if params.noise > 0.0 {
                        noise.sample(rng)
                    } else {
                        0.0
                    };
                    pts.push(eye + d * (t + e));
                    normals.push(n);
                }
            }
        }
        Ok((pts, normals))
    }

    /// Several depth images from cameras on a ring around `target` ([`ViewRing`]), each with
    /// PCA normals estimated toward its own sensor ([`estimate_normals`] with `ring.normal_k`
    /// neighbours), merged into one cloud; also returns the camera centres. View `v` draws its
    /// noise from stream `v` of `seed` ([`task_rng`]), so the result does not depend on the
    /// order or thread the views are taken in.
    pub fn scan_views(
        &self,
        target: Vector3,
        ring: &ViewRing,
        params: &ScanParams,
        seed: u64,
    ) -> Result<(PointCloud, Vec<Vector3>), HftsError> {
        ring.validate()?;
        let mut merged: Option<PointCloud> = None;
        let mut eyes = Vec::with_capacity(ring.views);
        for v in 0..ring.views {
            let az = ring.azimuth + v as f64 * std::f64::consts::TAU / ring.views as f64;
            let cam = Camera::orbit(target, ring.distance, az, ring.elevation);
            eyes.push(Vector3::from(cam.eye));
            let c = self.scan(&cam, params, &mut task_rng(seed, v as u64))?;
            let c = estimate_normals(&c, ring.normal_k, Orientation::Auto)?;
            merged = Some(match merged {
                None => c,
                Some(m) => m.merge(&c)?,
            });
        }
        let cloud = merged.ok_or_else(|| HftsError::param("views", 0, "must be positive"))?;
        Ok((cloud, eyes))
    }
}

/// Cameras evenly spaced in azimuth on a circle around the object, for [`Scene::scan_views`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ViewRing {
    /// Number of views (≥ 1).
    pub views: usize,
    /// Camera distance from the target (the mesh's units).
    pub distance: f64,
    /// Azimuth of the first view, radians.
    pub azimuth: f64,
    /// Elevation of every view above the target's horizontal plane, radians.
    pub elevation: f64,
    /// Neighbours of the PCA normal estimate (enough to average the depth noise out).
    pub normal_k: usize,
}

impl Default for ViewRing {
    fn default() -> Self {
        Self {
            views: 4,
            distance: 1.0,
            azimuth: 0.4,
            elevation: 0.35,
            normal_k: 30,
        }
    }
}

impl ViewRing {
    /// Checks the ring: at least one view, a finite positive distance, finite angles, `normal_k
    /// ≥ 3`.
    pub fn validate(&self) -> Result<(), HftsError> {
        if self.views == 0 || self.views > 10_000 {
            return Err(HftsError::param(
                "views",
                self.views,
                "must be in 1..=10000",
            ));
        }
        if !(self.distance.is_finite() && self.distance > 0.0) {
            return Err(HftsError::param(
                "distance",
                self.distance,
                "must be finite and positive",
            ));
        }
        if !(self.azimuth.is_finite() && self.elevation.is_finite()) {
            return Err(HftsError::param(
                "azimuth/elevation",
                format!("{}/{}", self.azimuth, self.elevation),
                "must be finite",
            ));
        }
        if self.normal_k < 3 {
            return Err(HftsError::param("normal_k", self.normal_k, "must be ≥ 3"));
        }
        Ok(())
    }
}
