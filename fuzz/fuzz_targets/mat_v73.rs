//! The v7.3 MAT reader never panics: opening, listing, decoding and slicing.
#![no_main]

use libfuzzer_sys::fuzz_target;
use support_graph::frame::matlab::v73::MatFile73;

fuzz_target!(|data: &[u8]| {
    let path = std::path::Path::new("fuzz.mat");
    let Ok(file) = MatFile73::from_bytes(path, data.to_vec()) else {
        return;
    };
    if let Ok(names) = file.variable_names() {
        for name in names.iter().take(8) {
            let _ = file.variable(name);
            let _ = file.dims(name);
            let _ = file.read_last_dim_slice::<u8>(name, 0);
            let _ = file.read_last_dim_slice::<f32>(name, 1);
        }
    }
});
