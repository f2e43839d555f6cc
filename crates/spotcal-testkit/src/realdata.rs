//! Where the real third-party data is: `../shared/realdata/` beside the project root
//! (see its README for sources, licences and ground truth). Read in place, never copied.

use std::path::PathBuf;

/// The `realdata` folder (it may not exist).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/realdata")
}

/// `root()/rel` if it exists; otherwise prints `skipped: ... not found` on stderr and
/// returns `None`, so a test can `let Some(p) = realdata(..) else { return };`.
pub fn realdata(rel: &str) -> Option<PathBuf> {
    let p = root().join(rel);
    if p.exists() {
        Some(p)
    } else {
        eprintln!("skipped: {} not found", p.display());
        None
    }
}
