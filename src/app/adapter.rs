//! Whether a graphics adapter answers before a window or an offscreen renderer is set up: wgpu
//! finds none on a machine without a Vulkan driver (or with `WGPU_BACKEND` naming a backend
//! that has none), and the window or renderer would then fail deep inside its setup.

use eframe::egui_wgpu::wgpu;

/// What a user is told to install or set when no adapter answers.
pub const INSTALL_HINT: &str = "install a graphics driver: Mesa's software Vulkan (Debian/Ubuntu: \
    mesa-vulkan-drivers, then WGPU_BACKEND=vulkan) or Mesa's OpenGL (libegl-mesa0, then \
    WGPU_BACKEND=gl); or unset WGPU_BACKEND so that wgpu tries every backend";

/// No graphics adapter answered.
#[derive(Debug, thiserror::Error)]
#[error(
    "no graphics adapter for backends {backends} (WGPU_BACKEND={env}): {reason}; {INSTALL_HINT}"
)]
pub struct NoAdapter {
    /// The backends tried, as wgpu names them.
    pub backends: String,
    /// `WGPU_BACKEND` as set, or "unset".
    pub env: String,
    /// wgpu's own reason.
    pub reason: String,
}

/// The adapter wgpu picks for the backends in `WGPU_BACKEND` (all where unset), headless.
///
/// # Errors
/// [`NoAdapter`] when none answers.
pub fn probe() -> Result<wgpu::AdapterInfo, NoAdapter> {
    let descriptor = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    let backends = format!("{:?}", descriptor.backends);
    let instance = wgpu::Instance::new(descriptor);
    let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        compatible_surface: None,
        ..Default::default()
    }));
    adapter.map(|a| a.get_info()).map_err(|e| NoAdapter {
        backends,
        env: std::env::var("WGPU_BACKEND").unwrap_or_else(|_| "unset".to_owned()),
        reason: e.to_string(),
    })
}

/// One line naming an adapter: name, backend, device type and driver.
#[must_use]
pub fn describe(info: &wgpu::AdapterInfo) -> String {
    format!(
        "{} ({:?}, {:?}, driver {} {})",
        info.name, info.backend, info.device_type, info.driver, info.driver_info
    )
}
