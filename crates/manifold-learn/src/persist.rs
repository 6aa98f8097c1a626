//! Versioned files: a JSON document with a format tag, a version and the hand's fingerprint,
//! written atomically (a temporary file renamed over the old one, so an interrupted write
//! leaves the previous state).

use crate::LearnError;
use hand_kin::Hand;
use hand_kin::reach::fingerprint;
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::path::Path;

/// The envelope of every file this crate writes.
#[derive(Serialize, serde::Deserialize)]
struct Envelope<T> {
    format: String,
    version: u32,
    hand: String,
    fingerprint: u64,
    body: T,
}

/// Writes `body` to `path` under `format`/`version` for `hand` (its name and fingerprint).
pub(crate) fn save<T: Serialize>(
    path: &Path,
    format: &str,
    version: u32,
    hand: &Hand,
    body: &T,
) -> Result<(), LearnError> {
    let io = |e: std::io::Error| LearnError::Io {
        path: path.display().to_string(),
        detail: e.to_string(),
    };
    let env = Envelope {
        format: format.to_string(),
        version,
        hand: hand.kin().name().to_string(),
        fingerprint: fingerprint(hand),
        body,
    };
    let text = serde_json::to_vec(&env).map_err(|e| LearnError::Format {
        path: path.display().to_string(),
        detail: e.to_string(),
    })?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io)?;
    }
    let tmp = path.with_extension("partial");
    std::fs::write(&tmp, text).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// Reads a file written by [`save`], checking its format, its version and that it belongs to
/// `hand` (its fingerprint).
pub(crate) fn load<T: DeserializeOwned>(
    path: &Path,
    format: &str,
    version: u32,
    hand: &Hand,
) -> Result<T, LearnError> {
    let bad = |detail: String| LearnError::Format {
        path: path.display().to_string(),
        detail,
    };
    let bytes = std::fs::read(path).map_err(|e| LearnError::Io {
        path: path.display().to_string(),
        detail: e.to_string(),
    })?;
    // The header first, so a foreign file is named as such rather than as a parse error deep
    // inside its body.
    #[derive(serde::Deserialize)]
    struct Head {
        format: String,
        version: u32,
        fingerprint: u64,
    }
    let head: Head = serde_json::from_slice(&bytes)
        .map_err(|e| bad(format!("not a {format} file, or truncated ({e})")))?;
    if head.format != format {
        return Err(bad(format!("a {} file, not {format}", head.format)));
    }
    if head.version != version {
        return Err(bad(format!(
            "{format} version {}, this build reads version {version}",
            head.version
        )));
    }
    let fp = fingerprint(hand);
    if fp != head.fingerprint {
        return Err(bad(format!(
            "made for another hand (fingerprint {:016x}, this hand {fp:016x})",
            head.fingerprint
        )));
    }
    let env: Envelope<T> = serde_json::from_slice(&bytes).map_err(|e| bad(e.to_string()))?;
    Ok(env.body)
}
