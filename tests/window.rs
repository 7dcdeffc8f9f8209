//! The window without a graphics adapter: a clear message naming what to install, no panic.

#![allow(clippy::unwrap_used, clippy::expect_used)]

#[test]
fn the_window_without_a_vulkan_driver_says_what_to_install() {
    // No Vulkan driver (no ICD files) and only Vulkan allowed: wgpu finds no adapter.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_support-graph"))
        .args(["gui", "builtin"])
        .env("WGPU_BACKEND", "vulkan")
        .env("VK_ICD_FILENAMES", "/nonexistent")
        .env("VK_DRIVER_FILES", "/nonexistent")
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .expect("run support-graph");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "panicked: {stderr}");
    assert!(
        stderr.contains("no graphics adapter")
            && stderr.contains("WGPU_BACKEND=vulkan")
            && stderr.contains("mesa-vulkan-drivers"),
        "message: {stderr}"
    );
    assert!(out.status.success(), "status {:?}: {stderr}", out.status);
}
