//! Which objects a hand can span: its pads' closest and widest spread over the table.

use hfts::Vector3;

/// How far apart the grasp fingertips' pads can be, over the table's configurations: the
/// largest pairwise pad distance of each configuration, at its smallest (`closed`: the hand
/// cannot bring its pads nearer together than this) and at its largest (`open`: its widest
/// grip).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Span {
    /// Smallest, over configurations, of the largest pairwise pad distance.
    pub closed: f64,
    /// Largest pairwise pad distance of any configuration.
    pub open: f64,
}

/// Whether a hand can span an object at all (see [`Span::fit`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fit {
    /// The object's size is within the hand's span.
    Spannable,
    /// The object's smallest width (over all directions) exceeds the hand's widest grip.
    TooLarge {
        /// The object's smallest width.
        width: f64,
        /// [`Span::open`].
        open: f64,
    },
    /// The object's largest extent (its diameter) is below the hand's closest pad spread.
    TooSmall {
        /// The object's diameter.
        extent: f64,
        /// [`Span::closed`].
        closed: f64,
    },
}

impl Span {
    /// The rule for objects a hand cannot span. Three contacts on an object lie within its
    /// diameter of each other, so an object whose diameter is below `closed` cannot be grasped
    /// with the three pads (*too small*, strict). An object whose smallest width exceeds `open`
    /// cannot be held across any of its widths (*too large*): near-strict for convex objects
    /// (three contacts in a patch narrower than the object face nearly the same way), a
    /// heuristic for non-convex ones (a handle thinner than the body can still be pinched) —
    /// which is why the report still plans in such cells and says when a grasp was found
    /// anyway. Widths are measured along the face normals of the points' convex hull and 2000
    /// directions of a half-sphere: the smallest width is exact for boxes and most polytopes
    /// (it can lie between two edges, then within about 2 % above), the diameter within 0.2 %.
    /// Fewer than two finite points give `Spannable`.
    pub fn fit(&self, points: &[Vector3]) -> Fit {
        self.judge(Self::widths(points))
    }

    /// An object's smallest width and diameter as [`Span::fit`] measures them from its points,
    /// `None` for fewer than two finite points. They do not depend on the hand: measure an
    /// object once and judge it against every hand's span with [`Span::judge`].
    pub fn widths(points: &[Vector3]) -> Option<(f64, f64)> {
        let pts: Vec<&Vector3> = points
            .iter()
            .filter(|p| p.iter().all(|x| x.is_finite()))
            .collect();
        if pts.len() < 2 {
            return None;
        }
        // Directions: the face normals of the points' convex hull (where the smallest width of
        // a polytope is found, unless between two edges) and 2000 of a Fibonacci half-sphere.
        let mut dirs: Vec<Vector3> = Vec::new();
        let pv: Vec<parry3d_f64::math::Vector> = pts
            .iter()
            .map(|p| parry3d_f64::math::Vector::new(p.x, p.y, p.z))
            .collect();
        if let Some(h) = parry3d_f64::shape::ConvexPolyhedron::from_convex_hull(&pv) {
            dirs.extend(
                h.faces()
                    .iter()
                    .map(|f| Vector3::new(f.normal.x, f.normal.y, f.normal.z)),
            );
        }
        let n = 2000;
        for k in 0..n {
            let z = 1.0 - (k as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let t = k as f64 * 2.399_963_229_728_653;
            dirs.push(Vector3::new(r * t.cos(), r * t.sin(), z));
        }
        let mut width = f64::INFINITY;
        let mut extent: f64 = 0.0;
        for d in &dirs {
            let (lo, hi) = pts
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                    let v = p.dot(d);
                    (lo.min(v), hi.max(v))
                });
            width = width.min(hi - lo);
            extent = extent.max(hi - lo);
        }
        Some((width, extent))
    }

    /// [`Span::fit`]'s verdict for an object of [`Span::widths`] `widths`.
    pub fn judge(&self, widths: Option<(f64, f64)>) -> Fit {
        let Some((width, extent)) = widths else {
            return Fit::Spannable;
        };
        if width > self.open {
            Fit::TooLarge {
                width,
                open: self.open,
            }
        } else if extent < self.closed {
            Fit::TooSmall {
                extent,
                closed: self.closed,
            }
        } else {
            Fit::Spannable
        }
    }
}
