//! Seeded random streams and the generic grasp distribution `D(r)` (A §3.2).

use crate::{Contact, Grasp, Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// The RNG of task `task` of a computation seeded with `seed`: independent ChaCha8 streams, so
/// work split over threads gives the same numbers whatever the thread count.
pub fn task_rng(seed: u64, task: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(task);
    rng
}

/// A point uniform on the unit sphere S².
pub fn unit_vector<R: Rng + ?Sized>(rng: &mut R) -> Vector3 {
    loop {
        let v = Vector3::new(
            rng.sample(StandardNormal),
            rng.sample(StandardNormal),
            rng.sample(StandardNormal),
        );
        let n = v.norm();
        if n > 1e-9 {
            return v / n;
        }
    }
}

/// A point uniform in the solid ball of radius `r`.
pub fn ball_point<R: Rng + ?Sized>(rng: &mut R, r: f64) -> Point3 {
    loop {
        let p = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if p.norm_squared() <= 1.0 {
            return Point3::from(p * r);
        }
    }
}

/// A grasp from `D(r) = B(r)^m × (S²)^m × {0}`: `m` contacts uniform in the ball of radius `r`,
/// normals uniform on the sphere, centre of mass at the origin.
pub fn sample_generic<R: Rng + ?Sized>(rng: &mut R, m: usize, r: f64) -> Grasp {
    let contacts = (0..m)
        .map(|_| Contact::new(ball_point(rng, r), unit_vector(rng)))
        .collect();
    Grasp::new(contacts, Point3::origin())
}

/// `count` grasps from `D(r)`, generated in chunks of 1024 with one stream per chunk (so the
/// result does not depend on how the caller parallelises).
pub fn sample_generic_set(seed: u64, count: usize, m: usize, r: f64) -> Vec<Grasp> {
    const CHUNK: usize = 1024;
    let mut out = Vec::with_capacity(count);
    let mut chunk = 0u64;
    while out.len() < count {
        let mut rng = task_rng(seed, chunk);
        let take = CHUNK.min(count - out.len());
        for _ in 0..take {
            out.push(sample_generic(&mut rng, m, r));
        }
        chunk += 1;
    }
    out
}
