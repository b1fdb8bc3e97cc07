//! Result files for Feldspar.
//!
//! This crate turns plain data (slices and small structs defined here, never
//! types of other Feldspar crates) into files:
//!
//! - [`atomic`]: every file is written to a temporary file in the same folder,
//!   `fsync`ed and renamed over the target, so readers never see half a file;
//! - [`csv`]: a tiny CSV writer with exactly round-tripping numbers;
//! - [`vtk`]: ParaView files (`.vtu` particles, `.vtp` segments, `.pvd` series);
//! - [`plots`]: PNG figures (stress–strain curves, line plots, mineral maps,
//!   crack rose diagrams) rendered with an embedded font, so they work on a
//!   machine without any system fonts.
//!
//! All fallible functions return [`ReportError`], which names the file.
//!
//! The unit tests write every kind of file into fresh folders under the
//! system temp dir and remove them afterwards; set
//! `FELDSPAR_REPORT_KEEP_TEST_OUTPUT=1` to keep them (e.g. to look at the PNGs).

#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod atomic;
pub mod csv;
mod error;
pub mod plots;
pub mod vtk;

pub use error::ReportError;
pub use plots::colours;

#[cfg(test)]
pub(crate) mod test_util {
    use std::path::{Path, PathBuf};
    use std::sync::atomic::{AtomicU64, Ordering};

    static COUNTER: AtomicU64 = AtomicU64::new(0);

    /// A fresh folder under the system temp dir, removed when dropped
    /// (kept if `FELDSPAR_REPORT_KEEP_TEST_OUTPUT` is set, for inspection).
    pub struct TestDir(PathBuf);

    impl TestDir {
        pub fn new(tag: &str) -> Self {
            let n = COUNTER.fetch_add(1, Ordering::Relaxed);
            let p = std::env::temp_dir().join(format!(
                "feldspar-report-test-{}-{}-{tag}",
                std::process::id(),
                n
            ));
            let _ = std::fs::remove_dir_all(&p);
            std::fs::create_dir_all(&p).unwrap();
            TestDir(p)
        }

        pub fn path(&self) -> &Path {
            &self.0
        }
    }

    impl Drop for TestDir {
        fn drop(&mut self) {
            if std::env::var_os("FELDSPAR_REPORT_KEEP_TEST_OUTPUT").is_none() {
                let _ = std::fs::remove_dir_all(&self.0);
            }
        }
    }
}
