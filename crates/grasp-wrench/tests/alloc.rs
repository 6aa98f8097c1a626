//! ARCHITECTURE's invariant: an evaluation through a reused `Evaluator` does not allocate once
//! its buffers have grown. A counting global allocator watches `q`, `force_closure`,
//! `q_if_above` and `sensitivity` on grasps of the sizes it has seen, flat wrench sets
//! (antipodal pinches) included. (One test in this binary:
//! the counter is global.)

use grasp_wrench::sampling::{sample_generic, task_rng};
use grasp_wrench::{Evaluator, Point3, QualityParams, SensitivityParams, Vector3};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn a_reused_evaluator_does_not_allocate() {
    let mut rng = task_rng(11, 0);
    let mut grasps: Vec<_> = (0..300)
        .map(|i| sample_generic(&mut rng, 3 + i % 3, 2.0))
        .collect();
    // Flat wrench sets too: antipodal pinches and planar grasps (lower-dimensional hulls).
    for i in 0..20 {
        let a = i as f64 * 0.3;
        let (c, s) = (a.cos(), a.sin());
        grasps.push(grasp_wrench::Grasp::from_points(
            &[Point3::new(c, s, 0.0), Point3::new(-c, -s, 0.0)],
            &[Vector3::new(-c, -s, 0.0), Vector3::new(c, s, 0.0)],
            Point3::origin(),
        ));
    }
    let p = QualityParams::with_mu(0.5);
    let sp = SensitivityParams {
        a: 0.1,
        b: 1.0,
        n: 8,
    };
    let mut ev = Evaluator::new();
    let run = |ev: &mut Evaluator| {
        let mut sum = 0.0;
        for g in &grasps {
            sum += ev.q(g, &p).unwrap();
            sum += ev.force_closure(g, &p).unwrap().is_force_closed() as u8 as f64;
            sum += ev.q_if_above(g, &p, 0.01).unwrap().unwrap_or(0.0);
            sum += ev.sensitivity(g, &p, &sp).unwrap();
        }
        sum
    };
    // Warm-up: the buffers grow to the largest grasp, hull and sensitivity grid.
    let first = run(&mut ev);
    let _ = run(&mut ev);
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    let again = run(&mut ev);
    let during = ALLOCATIONS.load(Ordering::Relaxed) - before;
    assert_eq!(first, again);
    assert_eq!(
        during, 0,
        "{during} allocations in 1,280 evaluations after warm-up"
    );
}
