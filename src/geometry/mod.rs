//! Geometry: the point cloud, surface normals and the room alignment (Manhattan world), so
//! that every later stage reasons in room coordinates: y up, the floor at y = 0, x and z along
//! the walls.

pub mod align;
pub mod analysis;
pub mod cloud;
pub mod lines;
pub mod normals;
pub mod room;

pub use align::{AlignConfig, Alignment, SurfaceCue, align_frame, align_frame_with};
pub use analysis::{FrameAnalysis, analyse};
pub use cloud::PointCloud;
pub use normals::Normals;
pub use room::RoomExtent;

/// Why a frame could not be aligned at all.
#[derive(Debug, thiserror::Error)]
pub enum GeometryError {
    #[error("{frame}: no valid depth (all {pixels} pixels are missing, NaN or not positive)")]
    NoDepth { frame: String, pixels: usize },
    #[error("{frame}: too few surface normals ({found}) to find the room's directions")]
    TooFewNormals { frame: String, found: usize },
}
