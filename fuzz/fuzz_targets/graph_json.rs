//! The scene graph loader never panics, whatever the bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = support_graph::graph::file::parse(text, std::path::Path::new("fuzz.graph.json"));
    }
});
