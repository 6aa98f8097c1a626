//! Parametric surfaces (A §3.3) and the four objects of our A-fig5/6 reproduction.
//!
//! Paper A's Alg. 1 needs a surface given by coordinates `(x, y) ↦ (c(x, y), n(x, y))`. The
//! paper's four surfaces (taken from its ref. 12) are not published, so we ship our own:
//! a bottle, a rounded box, a mug-like body and an egg. Each is a closed surface that is
//! star-shaped about its centre and given implicitly by a smooth `F(x) = 0` (`F < 0` inside);
//! coordinates are spherical angles `(u, v)` of the ray from the centre, the point is where
//! the ray meets the surface and the normal is `−∇F/‖∇F‖` (inward). Normals are therefore exact
//! and smooth everywhere, poles included, which finite-difference gradient ascent needs.

use crate::{Point3, Vector3};
use rand::Rng;
use std::f64::consts::{PI, TAU};

/// A surface with coordinates: point and inward unit normal as smooth functions of `uv`.
pub trait ParametricSurface: Send + Sync {
    /// A short name for reports.
    fn name(&self) -> &str;
    /// The point and the inward unit normal at coordinates `uv`.
    fn eval(&self, uv: [f64; 2]) -> (Point3, Vector3);
    /// The coordinate rectangle `[[u_min, u_max], [v_min, v_max]]`.
    fn domain(&self) -> [[f64; 2]; 2];
    /// Brings coordinates that left the domain back into it (periodic or reflecting).
    fn wrap(&self, uv: [f64; 2]) -> [f64; 2];
    /// The area element `‖∂c/∂u × ∂c/∂v‖` at `uv`.
    fn area_element(&self, uv: [f64; 2]) -> f64;
    /// An upper bound of [`ParametricSurface::area_element`] over the domain.
    fn max_area_element(&self) -> f64;
    /// The centre of mass of the enclosed solid (uniform density).
    fn centre_of_mass(&self) -> Point3;
}

/// `count` coordinates uniform with respect to surface area (rejection sampling on the area
/// element).
pub fn sample_uniform<S: ParametricSurface + ?Sized, R: Rng + ?Sized>(
    surface: &S,
    rng: &mut R,
    count: usize,
) -> Vec<[f64; 2]> {
    let [[u0, u1], [v0, v1]] = surface.domain();
    let bound = surface.max_area_element();
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let uv = [rng.random_range(u0..u1), rng.random_range(v0..v1)];
        if rng.random::<f64>() * bound <= surface.area_element(uv) {
            out.push(uv);
        }
    }
    out
}

/// The implicit function of one of our objects.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// `(ρ/R(z))^(2e) + (z/h)^q − 1` with a radius profile `R(z)`.
    Revolved {
        /// Radius profile.
        profile: Profile,
        /// Radial exponent `e` (1: round sides, larger: flatter sides).
        e: i32,
        /// Even axial exponent `q`.
        q: i32,
        /// Half height.
        h: f64,
    },
    /// The superellipsoid `(x/a)^p + (y/b)^p + (z/c)^p − 1`, `p` even.
    SuperEllipsoid {
        /// Half extents.
        half: [f64; 3],
        /// Even exponent.
        p: i32,
    },
}

/// Radius profile `R(z)` of a surface of revolution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Profile {
    /// `R(z) = r0 + k·z`.
    Linear {
        /// Radius at `z = 0`.
        r0: f64,
        /// Slope.
        k: f64,
    },
    /// A body of radius `body` below `z0` and a neck of radius `neck` above `z1`, joined by a
    /// cosine shoulder.
    Neck {
        /// Body radius.
        body: f64,
        /// Neck radius.
        neck: f64,
        /// Shoulder start.
        z0: f64,
        /// Shoulder end.
        z1: f64,
    },
}

impl Profile {
    fn eval(&self, z: f64) -> (f64, f64) {
        match *self {
            Profile::Linear { r0, k } => (r0 + k * z, k),
            Profile::Neck { body, neck, z0, z1 } => {
                if z <= z0 {
                    (body, 0.0)
                } else if z >= z1 {
                    (neck, 0.0)
                } else {
                    let t = (z - z0) / (z1 - z0);
                    let s = 0.5 * (1.0 + (PI * t).cos());
                    let ds = -0.5 * PI * (PI * t).sin() / (z1 - z0);
                    (neck + (body - neck) * s, (body - neck) * ds)
                }
            }
        }
    }
}

impl Shape {
    /// `F(x)` and `∇F(x)`.
    pub fn value_grad(&self, x: &Vector3) -> (f64, Vector3) {
        match *self {
            Shape::Revolved { profile, e, q, h } => {
                let rho2 = x.x * x.x + x.y * x.y;
                let (r, dr) = profile.eval(x.z);
                let s = rho2 / (r * r);
                let se = s.powi(e);
                let dse = e as f64 * s.powi(e - 1); // d(s^e)/ds
                let zq = (x.z / h).powi(q);
                let dzq = q as f64 * (x.z / h).powi(q - 1) / h;
                let f = se + zq - 1.0;
                let ds_dx = 2.0 * x.x / (r * r);
                let ds_dy = 2.0 * x.y / (r * r);
                let ds_dz = -2.0 * rho2 * dr / (r * r * r);
                (f, Vector3::new(dse * ds_dx, dse * ds_dy, dse * ds_dz + dzq))
            }
            Shape::SuperEllipsoid { half, p } => {
                let mut f = -1.0;
                let mut g = Vector3::zeros();
                for k in 0..3 {
                    let t = x[k] / half[k];
                    f += t.powi(p);
                    g[k] = p as f64 * t.powi(p - 1) / half[k];
                }
                (f, g)
            }
        }
    }
}

/// A closed surface star-shaped about the origin, `F(x) = 0`, with spherical coordinates
/// `u ∈ [0, 2π)` (azimuth) and `v ∈ [0, π]` (polar angle).
#[derive(Debug, Clone)]
pub struct StarSurface {
    name: String,
    shape: Shape,
    r_max: f64,
    com: Point3,
    max_area: f64,
}

impl StarSurface {
    /// A surface from an implicit shape; `r_max` bounds the distance of the surface from the
    /// origin. Precomputes the centre of mass and the area bound on a 512 × 256 grid.
    pub fn new(name: &str, shape: Shape, r_max: f64) -> Self {
        let mut s = Self {
            name: name.to_string(),
            shape,
            r_max,
            com: Point3::origin(),
            max_area: 0.0,
        };
        let (nu, nv) = (512, 256);
        let (mut vol, mut mom, mut amax) = (0.0, Vector3::zeros(), 0.0f64);
        for i in 0..nu {
            for j in 0..nv {
                let uv = [
                    (i as f64 + 0.5) * TAU / nu as f64,
                    (j as f64 + 0.5) * PI / nv as f64,
                ];
                let w = dir(uv);
                let rho = s.radius(&w);
                let sv = uv[1].sin();
                vol += rho.powi(3) / 3.0 * sv;
                mom += w * (rho.powi(4) / 4.0 * sv);
                amax = amax.max(s.area_element(uv));
            }
        }
        s.com = Point3::from(mom / vol);
        s.max_area = amax * 1.25;
        s
    }

    /// The bottle: a round body, a cosine shoulder and a neck, flat-ish bottom and cap.
    pub fn bottle() -> Self {
        let profile = Profile::Neck {
            body: 0.42,
            neck: 0.16,
            z0: 0.1,
            z1: 0.55,
        };
        Self::new(
            "bottle",
            Shape::Revolved {
                profile,
                e: 1,
                q: 8,
                h: 1.0,
            },
            2.0,
        )
    }

    /// The rounded box: superellipsoid of exponent 8, 1.1 × 0.8 × 1.6.
    pub fn rounded_box() -> Self {
        Self::new(
            "box",
            Shape::SuperEllipsoid {
                half: [0.55, 0.4, 0.8],
                p: 8,
            },
            2.0,
        )
    }

    /// The mug-like body: a slightly flared cylinder with rounded rims (no handle).
    pub fn mug() -> Self {
        let profile = Profile::Linear { r0: 0.5, k: 0.08 };
        Self::new(
            "mug",
            Shape::Revolved {
                profile,
                e: 3,
                q: 6,
                h: 0.75,
            },
            2.0,
        )
    }

    /// The egg: an ellipsoid of revolution whose radius grows with height.
    pub fn egg() -> Self {
        let profile = Profile::Linear { r0: 0.55, k: 0.14 };
        Self::new(
            "egg",
            Shape::Revolved {
                profile,
                e: 1,
                q: 2,
                h: 0.85,
            },
            2.0,
        )
    }

    /// The implicit shape.
    pub fn shape(&self) -> &Shape {
        &self.shape
    }

    /// Distance from the origin to the surface along the unit direction `w`.
    pub fn radius(&self, w: &Vector3) -> f64 {
        let (mut lo, mut hi) = (0.0, self.r_max);
        let mut t = 0.5 * self.r_max;
        for _ in 0..100 {
            let (f, g) = self.shape.value_grad(&(w * t));
            if f > 0.0 {
                hi = t;
            } else {
                lo = t;
            }
            let slope = g.dot(w);
            let mut next = if slope > 0.0 { t - f / slope } else { f64::NAN };
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            if (next - t).abs() <= 1e-15 * self.r_max || hi - lo <= 1e-15 * self.r_max {
                return next;
            }
            t = next;
        }
        t
    }
}

fn dir(uv: [f64; 2]) -> Vector3 {
    let (su, cu) = uv[0].sin_cos();
    let (sv, cv) = uv[1].sin_cos();
    Vector3::new(sv * cu, sv * su, cv)
}

/// Our four A-fig5/6 surfaces: bottle, box, mug, egg.
pub fn paper_a_surfaces() -> Vec<StarSurface> {
    vec![
        StarSurface::bottle(),
        StarSurface::rounded_box(),
        StarSurface::mug(),
        StarSurface::egg(),
    ]
}

impl ParametricSurface for StarSurface {
    fn name(&self) -> &str {
        &self.name
    }

    fn eval(&self, uv: [f64; 2]) -> (Point3, Vector3) {
        let w = dir(uv);
        let p = w * self.radius(&w);
        let (_, g) = self.shape.value_grad(&p);
        (Point3::from(p), -g.normalize())
    }

    fn domain(&self) -> [[f64; 2]; 2] {
        [[0.0, TAU], [0.0, PI]]
    }

    fn wrap(&self, uv: [f64; 2]) -> [f64; 2] {
        let [mut u, mut v] = uv;
        // Reflect over the poles (crossing a pole turns the azimuth by π).
        v = v.rem_euclid(TAU);
        if v > PI {
            v = TAU - v;
            u += PI;
        }
        [u.rem_euclid(TAU), v]
    }

    fn area_element(&self, uv: [f64; 2]) -> f64 {
        // dA = ρ² / ⟨ω, n_out⟩ dω and dω = sin v du dv.
        let w = dir(uv);
        let rho = self.radius(&w);
        let (_, g) = self.shape.value_grad(&(w * rho));
        let cos = w.dot(&g.normalize()).max(1e-6);
        rho * rho / cos * uv[1].sin()
    }

    fn max_area_element(&self) -> f64 {
        self.max_area
    }

    fn centre_of_mass(&self) -> Point3 {
        self.com
    }
}
