//! Helpers shared by the integration tests.

#![allow(dead_code)]

pub mod mat_v5;
pub mod nyu_fixture;
pub mod nyu_writer;

use std::path::PathBuf;

/// `../shared` beside the project's root, holding the real NYUv2 samples and MATLAB files.
/// Where it is missing, a test fails with a clear message when `CI` is set, and otherwise
/// prints that it skipped and why, and returns `None`.
pub fn shared_dir(test: &str) -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared");
    if dir.join("nyuv2/README.md").is_file() {
        return Some(dir);
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "{test}: needs the shared test data at {} (the NYUv2 samples and MATLAB test files); \
         CI is set, so this is a failure",
        dir.display()
    );
    eprintln!(
        "{test}: SKIPPED: no shared test data at {} (a clone without ../shared)",
        dir.display()
    );
    None
}

/// A graph-construction object for region `region` (instance `region + 1`) of a working class,
/// with no geometry.
pub fn graph_object(
    region: usize,
    class: &str,
    supporter: support_graph::regions::truth::RegionSupporter,
) -> support_graph::graph::build::GraphObject {
    support_graph::graph::build::GraphObject {
        region,
        instance: Some(region as u16 + 1),
        class: support_graph::frame::classes::ClassList::builtin()
            .working_id(class)
            .unwrap_or_else(|| panic!("no working class {class}")),
        supporter,
        colour: None,
        bbox: None,
        z_range: None,
        box_min: None,
        box_max: None,
        view: None,
        neighbours: Vec::new(),
    }
}
