//! The hand as points for scene files: its collision shapes' surfaces sampled at a spacing and
//! placed by forward kinematics and the hand pose.

use crate::Hand;
use crate::model::{Shape, Workspace};
use hfts::Vector3;
use nalgebra::{Isometry3, Point3};

/// Points on every collision shape of the hand (surfaces of boxes, spheres, cylinders,
/// capsules; the vertices of meshes) about `spacing` apart, in the object frame, with the link
/// index of each point.
pub fn hand_points(
    hand: &Hand,
    ws: &Workspace,
    pose: &Isometry3<f64>,
    spacing: f64,
) -> Vec<(Vector3, usize)> {
    let s = spacing.max(1e-4);
    let mut out = Vec::new();
    for (l, cols) in hand.kin.collisions.iter().enumerate() {
        let frame = pose * ws.links[l];
        for c in cols {
            let f = frame * c.origin;
            let mut push = |p: Vector3| out.push(((f * Point3::from(p)).coords, l));
            match &c.shape {
                Shape::Box(d) => {
                    let n: Vec<usize> =
                        d.iter().map(|x| ((x / s).ceil() as usize).max(1)).collect();
                    for i in 0..=n[0] {
                        for j in 0..=n[1] {
                            for k in 0..=n[2] {
                                let on = i == 0
                                    || i == n[0]
                                    || j == 0
                                    || j == n[1]
                                    || k == 0
                                    || k == n[2];
                                if on {
                                    push(Vector3::new(
                                        d[0] * (i as f64 / n[0] as f64 - 0.5),
                                        d[1] * (j as f64 / n[1] as f64 - 0.5),
                                        d[2] * (k as f64 / n[2] as f64 - 0.5),
                                    ));
                                }
                            }
                        }
                    }
                }
                Shape::Sphere(r) => sphere(*r, s, Vector3::zeros(), &mut push),
                Shape::Cylinder(r, len) | Shape::Capsule(r, len) => {
                    let rings = ((len / s).ceil() as usize).max(1);
                    let around = ((std::f64::consts::TAU * r / s).ceil() as usize).max(6);
                    for i in 0..=rings {
                        let z = len * (i as f64 / rings as f64 - 0.5);
                        for k in 0..around {
                            let a = std::f64::consts::TAU * k as f64 / around as f64;
                            push(Vector3::new(r * a.cos(), r * a.sin(), z));
                        }
                    }
                    if matches!(c.shape, Shape::Capsule(..)) {
                        sphere(*r, s, Vector3::new(0.0, 0.0, len / 2.0), &mut push);
                        sphere(*r, s, Vector3::new(0.0, 0.0, -len / 2.0), &mut push);
                    }
                }
                Shape::Mesh(path, scale) => {
                    if let Ok(v) = crate::collision::mesh_vertices(path, scale) {
                        for p in v {
                            push(Vector3::new(p[0], p[1], p[2]));
                        }
                    }
                }
            }
        }
    }
    out
}

/// Points on a sphere (a Fibonacci lattice at about `spacing`).
fn sphere(r: f64, spacing: f64, c: Vector3, push: &mut impl FnMut(Vector3)) {
    let n = ((4.0 * std::f64::consts::PI * r * r / (spacing * spacing)).ceil() as usize).max(12);
    for i in 0..n {
        let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
        let rr = (1.0 - z * z).sqrt();
        let a = i as f64 * 2.399_963_229_728_653;
        push(c + Vector3::new(rr * a.cos(), rr * a.sin(), z) * r);
    }
}
