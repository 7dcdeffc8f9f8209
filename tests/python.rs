//! The Python package (`python/`): built with maturin into the virtual environment `.ci/run`
//! makes (`target/python-venv`, or `SUPPORT_GRAPH_VENV`), then its pytest tests run against
//! this build's command line binary (they compare its graph files byte for byte). Where the
//! environment is missing, the test fails with a clear message when `CI` is set, and otherwise
//! prints that it skipped and why.
//!
//! The extension builds in the dev profile into `target/python` (its own folder: this test's
//! cargo holds `target/debug`), so a build after the first only recompiles what changed.

use std::path::{Path, PathBuf};
use std::process::Command;

fn venv(root: &Path) -> PathBuf {
    std::env::var_os("SUPPORT_GRAPH_VENV")
        .map_or_else(|| root.join("target/python-venv"), PathBuf::from)
}

#[test]
fn python_package_tests_pass() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let venv = venv(root);
    let bin = venv.join("bin");
    let (python, maturin) = (bin.join("python"), bin.join("maturin"));
    let ready = python.is_file()
        && maturin.is_file()
        && Command::new(&python)
            .args(["-c", "import numpy, networkx, pytest"])
            .status()
            .is_ok_and(|s| s.success());
    if !ready {
        let why = format!(
            "no Python environment with maturin, numpy, networkx and pytest at {} \
             (.ci/run makes it: python3 -m venv target/python-venv && \
             target/python-venv/bin/pip install maturin numpy networkx pytest)",
            venv.display()
        );
        assert!(
            std::env::var_os("CI").is_none(),
            "{why}; CI is set, so this is a failure"
        );
        eprintln!("python_package_tests_pass: SKIPPED: {why}");
        return;
    }
    let path = std::env::join_paths(std::iter::once(bin.clone()).chain(std::env::split_paths(
        &std::env::var_os("PATH").unwrap_or_default(),
    )))
    .expect("PATH");
    let built = Command::new(&maturin)
        .args(["develop", "--quiet"])
        .current_dir(root.join("python"))
        .env("VIRTUAL_ENV", &venv)
        .env("PATH", &path)
        .env("PYO3_PYTHON", &python)
        .env("CARGO_TARGET_DIR", root.join("target/python"))
        .status()
        .expect("running maturin");
    assert!(
        built.success(),
        "maturin develop failed in python/ (its output is above)"
    );
    let tested = Command::new(&python)
        .args([
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:cacheprovider",
            "python/tests",
        ])
        .current_dir(root)
        .env("SUPPORT_GRAPH_BIN", env!("CARGO_BIN_EXE_support-graph"))
        .env("PATH", &path)
        .status()
        .expect("running pytest");
    assert!(
        tested.success(),
        "the Python package's tests failed (pytest's report is above)"
    );
}
