//! Helpers shared by the integration tests that drive the binary.
// Each test crate uses its own subset of these.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;

pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_morphgen"))
}

/// A fresh, empty scratch folder `morphgen-<prefix>-<pid>-<name>` in the temp dir.
pub fn scratch(prefix: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("morphgen-{prefix}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The Python interpreter of the tests that read datasets from Python: `MORPHGEN_PYTHON`,
/// which `scripts/test` sets to the project-local `.venv` made from scripts/requirements.txt.
pub fn python() -> Command {
    match std::env::var_os("MORPHGEN_PYTHON") {
        Some(p) if !p.is_empty() => Command::new(p),
        _ => panic!(
            "MORPHGEN_PYTHON is not set: run the tests with scripts/test (it makes .venv from \
             scripts/requirements.txt), or set MORPHGEN_PYTHON to a python that has those packages"
        ),
    }
}
