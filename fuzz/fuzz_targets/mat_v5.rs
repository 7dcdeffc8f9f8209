//! The v5 MAT reader never panics, whatever the bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(vars) = support_graph::frame::matlab::v5::read_bytes(data) {
        for (_, v) in vars {
            let _ = (v.dims(), v.cell_texts(), v.len());
        }
    }
});
