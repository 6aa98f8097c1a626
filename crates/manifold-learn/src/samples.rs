//! A set of samples in ℝᵈ: the one data type the mixture, the forest and the memory share.

use crate::LearnError;
use serde::{Deserialize, Serialize};

/// `n` samples of dimension `d`, stored row by row (sample `i` is `data[i·d .. (i+1)·d]`), all
/// finite. Built only through checked constructors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawSamples", into = "RawSamples")]
pub struct Samples {
    dim: usize,
    data: Vec<f64>,
}

#[derive(Serialize, Deserialize)]
struct RawSamples {
    dim: usize,
    data: Vec<f64>,
}

impl TryFrom<RawSamples> for Samples {
    type Error = LearnError;
    fn try_from(r: RawSamples) -> Result<Self, LearnError> {
        Samples::new(r.dim, r.data)
    }
}

impl From<Samples> for RawSamples {
    fn from(s: Samples) -> Self {
        RawSamples {
            dim: s.dim,
            data: s.data,
        }
    }
}

impl Samples {
    /// Samples from row-major data. Errors: `dim = 0`, a length that is not a multiple of `dim`,
    /// a non-finite value (named by sample and coordinate).
    pub fn new(dim: usize, data: Vec<f64>) -> Result<Self, LearnError> {
        if dim == 0 {
            return Err(LearnError::param("dimension", 0, "at least 1"));
        }
        if data.len() % dim != 0 {
            return Err(LearnError::Dimension {
                what: "sample data length",
                got: data.len(),
                expected: data.len().div_ceil(dim) * dim,
            });
        }
        check_finite("samples", dim, &data)?;
        Ok(Samples { dim, data })
    }

    /// Samples from rows (each of length `dim`).
    pub fn from_rows<R: AsRef<[f64]>>(dim: usize, rows: &[R]) -> Result<Self, LearnError> {
        let mut data = Vec::with_capacity(rows.len() * dim);
        for r in rows {
            let r = r.as_ref();
            if r.len() != dim {
                return Err(LearnError::Dimension {
                    what: "sample",
                    got: r.len(),
                    expected: dim,
                });
            }
            data.extend_from_slice(r);
        }
        Samples::new(dim, data)
    }

    /// An empty set of dimension `dim`.
    pub fn empty(dim: usize) -> Result<Self, LearnError> {
        Samples::new(dim, Vec::new())
    }

    /// Dimension d.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of samples n.
    pub fn len(&self) -> usize {
        self.data.len() / self.dim
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// Sample `i` (panics if out of range, like slice indexing).
    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.dim..(i + 1) * self.dim]
    }

    /// All samples, row-major.
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// Iterator over the samples.
    pub fn rows(&self) -> std::slice::ChunksExact<'_, f64> {
        self.data.chunks_exact(self.dim)
    }

    /// Appends a sample (checked).
    pub fn push(&mut self, x: &[f64]) -> Result<(), LearnError> {
        if x.len() != self.dim {
            return Err(LearnError::Dimension {
                what: "sample",
                got: x.len(),
                expected: self.dim,
            });
        }
        check_finite("sample", self.dim, x).map_err(|e| match e {
            LearnError::NonFinite {
                what, col, value, ..
            } => LearnError::NonFinite {
                what,
                row: self.len(),
                col,
                value,
            },
            e => e,
        })?;
        self.data.extend_from_slice(x);
        Ok(())
    }

    /// Appends all samples of `other` (same dimension).
    pub fn extend(&mut self, other: &Samples) -> Result<(), LearnError> {
        if other.dim != self.dim {
            return Err(LearnError::Dimension {
                what: "appended samples",
                got: other.dim,
                expected: self.dim,
            });
        }
        self.data.extend_from_slice(&other.data);
        Ok(())
    }

    /// The samples at `indices`, in that order (indices out of range are an error).
    pub fn select(&self, indices: &[usize]) -> Result<Samples, LearnError> {
        let mut data = Vec::with_capacity(indices.len() * self.dim);
        for &i in indices {
            if i >= self.len() {
                return Err(LearnError::param(
                    "sample index",
                    i,
                    "below the number of samples",
                ));
            }
            data.extend_from_slice(self.row(i));
        }
        Ok(Samples {
            dim: self.dim,
            data,
        })
    }

    /// Per-coordinate mean (zeros for an empty set).
    pub fn mean(&self) -> Vec<f64> {
        let mut m = vec![0.0; self.dim];
        for r in self.rows() {
            for (a, b) in m.iter_mut().zip(r) {
                *a += b;
            }
        }
        let n = self.len().max(1) as f64;
        m.iter_mut().for_each(|a| *a /= n);
        m
    }
}

/// The largest magnitude a value may have anywhere in this crate's data (samples, means,
/// queries). Beyond it, the variances, Mahalanobis distances and standardisations that EM, the
/// regression and the forest compute overflow to ±∞ or NaN; hand configurations, pad codes and
/// the like are nowhere near it.
pub const MAX_MAGNITUDE: f64 = 1e100;

/// The first non-finite value of row-major `data`, or the first beyond ±[`MAX_MAGNITUDE`], as
/// an error.
pub(crate) fn check_finite(what: &'static str, dim: usize, data: &[f64]) -> Result<(), LearnError> {
    match data
        .iter()
        .position(|x| !(x.is_finite() && x.abs() <= MAX_MAGNITUDE))
    {
        None => Ok(()),
        Some(p) => Err(LearnError::NonFinite {
            what,
            row: p / dim,
            col: p % dim,
            value: data[p],
        }),
    }
}
