//! The reachability cache: a versioned binary file with an FNV-1a checksum, tied to its hand by
//! a fingerprint, in the user's cache folder.

use super::*;
use crate::HandError;
use crate::collision::CollisionModel;
use crate::hand::Hand;
use std::io::{Read, Write};
use std::path::Path;

/// FNV-1a offset basis.
const FNV_BASIS: u64 = 0xcbf2_9ce4_8422_2325;

/// One FNV-1a step over `bytes`.
fn fnv1a(h: u64, bytes: &[u8]) -> u64 {
    bytes
        .iter()
        .fold(h, |h, b| (h ^ *b as u64).wrapping_mul(0x0100_0000_01b3))
}

/// FNV-1a of the URDF's kinematics, its collision geometry (the table keeps only
/// self-collision-free samples; meshes by file name and scale) and the description, to tie a
/// cache to its hand.
pub fn fingerprint(hand: &Hand) -> u64 {
    let mut h = FNV_BASIS;
    let mut eat = |b: &[u8]| h = fnv1a(h, b);
    let iso_bytes = |iso: &nalgebra::Isometry3<f64>| -> Vec<u8> {
        iso.translation
            .vector
            .iter()
            .chain(iso.rotation.coords.iter())
            .flat_map(|v| v.to_le_bytes())
            .collect()
    };
    for j in &hand.kin.joints {
        eat(j.name.as_bytes());
        eat(&iso_bytes(&j.origin));
        for v in j.axis.iter() {
            eat(&v.to_le_bytes());
        }
        if let Some(d) = j.drive {
            eat(&(d.dof as u64).to_le_bytes());
            eat(&d.multiplier.to_le_bytes());
            eat(&d.offset.to_le_bytes());
        }
    }
    for d in &hand.kin.dofs {
        eat(&d.lower.to_le_bytes());
        eat(&d.upper.to_le_bytes());
    }
    for (l, cols) in hand.kin.collisions.iter().enumerate() {
        eat(&(l as u64).to_le_bytes());
        for c in cols {
            eat(&iso_bytes(&c.origin));
            let dims: Vec<f64> = match &c.shape {
                crate::model::Shape::Box(d) => d.to_vec(),
                crate::model::Shape::Cylinder(r, len) => vec![1.0, *r, *len],
                crate::model::Shape::Capsule(r, len) => vec![2.0, *r, *len],
                crate::model::Shape::Sphere(r) => vec![3.0, *r],
                crate::model::Shape::Mesh(path, scale) => {
                    if let Some(n) = path.file_name() {
                        eat(n.as_encoded_bytes());
                    }
                    scale.to_vec()
                }
            };
            for v in dims {
                eat(&v.to_le_bytes());
            }
        }
    }
    for &t in &hand.grasp {
        let tip = &hand.tips[t];
        eat(tip.name.as_bytes());
        for v in tip.point.iter().chain(tip.normal.iter()) {
            eat(&v.to_le_bytes());
        }
    }
    h
}

const MAGIC: &[u8; 8] = b"HKREACH1";
/// Version 2 appends an FNV-1a checksum of everything before it.
const VERSION: u32 = 2;

/// A writer that keeps the FNV-1a hash of what passes through.
struct Hashing<W> {
    inner: W,
    hash: u64,
}

impl<W: std::io::Write> std::io::Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hash = fnv1a(self.hash, &buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl TableHand {
    /// Writes the versioned binary cache.
    pub fn save(&self, path: &Path) -> Result<(), HandError> {
        let io = |e| HandError::Io {
            path: path.to_path_buf(),
            error: e,
        };
        let f = std::fs::File::create(path).map_err(io)?;
        let mut w = Hashing {
            inner: std::io::BufWriter::new(f),
            hash: FNV_BASIS,
        };
        let dofs = self.hand.dof_count();
        let res = (|| -> std::io::Result<()> {
            w.write_all(MAGIC)?;
            w.write_all(&VERSION.to_le_bytes())?;
            w.write_all(&self.fingerprint.to_le_bytes())?;
            w.write_all(&(dofs as u32).to_le_bytes())?;
            w.write_all(&(self.sampled as u64).to_le_bytes())?;
            w.write_all(&(self.table.len() as u64).to_le_bytes())?;
            w.write_all(&self.table.tie().to_le_bytes())?;
            w.write_all(&self.table.cap().to_le_bytes())?;
            for (c, q, a) in (0..self.table.len()).filter_map(|i| self.table.entry(i)) {
                for v in c {
                    w.write_all(&v.to_le_bytes())?;
                }
                for v in q {
                    w.write_all(&v.to_le_bytes())?;
                }
                w.write_all(&a.to_le_bytes())?;
            }
            let sum = w.hash;
            w.inner.write_all(&sum.to_le_bytes())?;
            w.flush()
        })();
        res.map_err(io)
    }

    /// Reads a cache written by [`TableHand::save`] for this very hand; anything else (another
    /// hand, another version, a truncated or corrupt file) is an error.
    pub fn load(hand: Hand, path: &Path) -> Result<Self, HandError> {
        let mut bytes = Vec::new();
        std::fs::File::open(path)
            .and_then(|mut f| f.read_to_end(&mut bytes))
            .map_err(|e| HandError::Io {
                path: path.to_path_buf(),
                error: e,
            })?;
        Self::from_bytes(hand, &bytes, path)
    }

    /// [`TableHand::load`] from memory; `path` names the cache in errors.
    pub fn from_bytes(hand: Hand, bytes: &[u8], path: &Path) -> Result<Self, HandError> {
        let bad = |reason: String| HandError::BadDescription {
            path: path.to_path_buf(),
            reason: format!("reachability cache: {reason}"),
        };
        // The checksum first: flipped bytes anywhere are refused before anything is parsed.
        if bytes.len() < 16 {
            return Err(bad("truncated".into()));
        }
        let (body, sum) = bytes.split_at(bytes.len() - 8);
        if body.get(..8) == Some(MAGIC.as_slice())
            && body.get(8..12) == Some(VERSION.to_le_bytes().as_slice())
            && fnv1a(FNV_BASIS, body) != u64::from_le_bytes(sum.try_into().unwrap())
        {
            return Err(bad("checksum mismatch: the file is damaged".into()));
        }
        let bytes = body;
        let mut pos = 0usize;
        let mut take = |n: usize| -> Result<&[u8], HandError> {
            let s = bytes
                .get(pos..pos + n)
                .ok_or_else(|| bad("truncated".into()))?;
            pos += n;
            Ok(s)
        };
        if take(8)? != MAGIC {
            return Err(bad("not a reachability cache".into()));
        }
        let version = u32::from_le_bytes(take(4)?.try_into().unwrap());
        if version != VERSION {
            return Err(bad(format!("version {version}, expected {VERSION}")));
        }
        let fp = u64::from_le_bytes(take(8)?.try_into().unwrap());
        if fp != fingerprint(&hand) {
            return Err(bad(
                "built for another hand or description (fingerprint differs)".into(),
            ));
        }
        let dofs = u32::from_le_bytes(take(4)?.try_into().unwrap()) as usize;
        if dofs != hand.dof_count() {
            return Err(bad(format!(
                "{dofs} DOFs, the hand has {}",
                hand.dof_count()
            )));
        }
        let sampled = u64::from_le_bytes(take(8)?.try_into().unwrap()) as usize;
        let n = u64::from_le_bytes(take(8)?.try_into().unwrap()) as usize;
        let tie = f64::from_le_bytes(take(8)?.try_into().unwrap());
        let cap = f64::from_le_bytes(take(8)?.try_into().unwrap());
        let entry = K3 * 8 + dofs * 4 + 8;
        // Untrusted count: checked, so a huge `n` cannot wrap the size test.
        let expected = n
            .checked_mul(entry)
            .and_then(|x| x.checked_add(8 + 4 + 8 + 4 + 8 + 8 + 8 + 8));
        if n == 0 || expected != Some(bytes.len()) {
            return Err(bad(format!("size does not match {n} entries")));
        }
        if !(tie.is_finite() && tie >= 0.0 && !cap.is_nan() && cap > 0.0) {
            return Err(bad(format!(
                "lookup parameters tie {tie}, cap {cap} are invalid"
            )));
        }
        let mut entries = Vec::with_capacity(n);
        for _ in 0..n {
            let mut c = [0.0; K3];
            for v in &mut c {
                *v = f64::from_le_bytes(take(8)?.try_into().unwrap());
            }
            let mut q = Vec::with_capacity(dofs);
            for _ in 0..dofs {
                q.push(f32::from_le_bytes(take(4)?.try_into().unwrap()));
            }
            let a = f64::from_le_bytes(take(8)?.try_into().unwrap());
            if !c.iter().all(|x| x.is_finite())
                || !q.iter().all(|x| x.is_finite())
                || !a.is_finite()
            {
                return Err(bad("non-finite entry".into()));
            }
            entries.push((c, q, a));
        }
        let params = TableParams {
            tie,
            cap,
            ..Default::default()
        };
        let collision = CollisionModel::new(&hand.kin)?;
        Self::from_entries(hand, collision, entries, sampled, &params, fp)
    }
}

/// The user's cache folder for reachability tables: `$XDG_CACHE_HOME/dexgrasp/tables`, else
/// `$HOME/.cache/dexgrasp/tables`; `None` when neither variable is set.
pub fn default_cache_dir() -> Option<std::path::PathBuf> {
    let base = std::env::var_os("XDG_CACHE_HOME")
        .filter(|v| !v.is_empty())
        .map(std::path::PathBuf::from)
        .or_else(|| {
            std::env::var_os("HOME")
                .filter(|v| !v.is_empty())
                .map(|h| std::path::PathBuf::from(h).join(".cache"))
        })?;
    Some(base.join("dexgrasp").join("tables"))
}

/// The cache file of `hand`'s table with `params` in folder `dir`: named by the hand's
/// fingerprint, the sample count, the adaptability threshold and the seed (everything that
/// decides the table's entries).
pub fn cache_file(dir: &Path, hand: &Hand, params: &TableParams) -> std::path::PathBuf {
    let safe: String = hand
        .desc
        .name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    dir.join(format!(
        "{safe}-{:016x}-{}-{:x}-{}-{}.reach",
        fingerprint(hand),
        params.samples,
        params.min_adaptability.to_bits(),
        params.seed,
        u8::from(params.self_collision),
    ))
}

/// Where a table came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TableSource {
    /// Read from this cache file.
    Cache(std::path::PathBuf),
    /// Sampled now, and written to this cache file (`None`: not cached, or writing failed —
    /// the reason is in the `String`).
    Built(Option<std::path::PathBuf>, Option<String>),
}

impl TableHand {
    /// The table of `hand` with `params` from the cache folder `dir` when a valid cache is
    /// there, else sampled in parallel (`on_sample` after each sample) and written there
    /// (atomically: a temporary file renamed). A cache that cannot be read (corrupt, another
    /// version) is rebuilt and replaced. `dir = None` never caches.
    pub fn load_or_build(
        hand: Hand,
        params: &TableParams,
        dir: Option<&Path>,
        on_sample: impl Fn() + Sync,
    ) -> Result<(Self, TableSource), HandError> {
        let file = dir.map(|d| cache_file(d, &hand, params));
        if let Some(f) = &file
            && f.is_file()
            && let Ok(t) = Self::load(hand.clone(), f)
            && t.sampled == params.samples
        {
            return Ok((
                t.with_leaf_budget(params.leaves),
                TableSource::Cache(f.clone()),
            ));
        }
        let t = Self::build_parallel(hand, params, on_sample)?;
        let Some(f) = file else {
            return Ok((t, TableSource::Built(None, None)));
        };
        let write = || -> Result<(), HandError> {
            let dir = f.parent().unwrap_or(Path::new("."));
            std::fs::create_dir_all(dir).map_err(|e| HandError::Io {
                path: dir.to_path_buf(),
                error: e,
            })?;
            let tmp = f.with_extension(format!("tmp{}", std::process::id()));
            t.save(&tmp)?;
            std::fs::rename(&tmp, &f).map_err(|e| HandError::Io {
                path: f.clone(),
                error: e,
            })
        };
        match write() {
            Ok(()) => Ok((t, TableSource::Built(Some(f), None))),
            Err(e) => Ok((t, TableSource::Built(None, Some(e.to_string())))),
        }
    }
}
