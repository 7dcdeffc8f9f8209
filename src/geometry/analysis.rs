//! Everything the geometry stage computes for a frame, in one pass: the point cloud, the
//! normals and the alignment, each computed once.

use super::room::RoomExtent;
use super::{AlignConfig, Alignment, Normals, PointCloud, SurfaceCue, align, lines, normals};

/// A frame's geometry.
pub struct FrameAnalysis {
    pub cloud: PointCloud,
    pub normals: Normals,
    pub alignment: Alignment,
    /// The room the frame sees along the aligned axes (the structure classes' evidence).
    pub room: RoomExtent,
}

impl FrameAnalysis {
    /// The camera's position in room coordinates.
    #[must_use]
    pub fn camera(&self) -> [f64; 3] {
        self.alignment.to_room([0.0, 0.0, 0.0])
    }
}

/// Computes the geometry of a frame. A frame that cannot be aligned gets the camera's own
/// axes ([`Alignment::unaligned`]) with the reason among its warnings, so that later stages
/// still run and the frame is flagged by its confidence of 0.
#[must_use]
pub fn analyse(
    frame: &crate::frame::Frame,
    cue: Option<&SurfaceCue>,
    cfg: &AlignConfig,
) -> FrameAnalysis {
    let cloud = PointCloud::from_depth(&frame.depth, &frame.intrinsics);
    let normals = normals::estimate(&cloud, cfg.normal_radius, cfg.edge_threshold);
    let valid = cloud.points.iter().any(|p| p[2].is_finite());
    let alignment = if valid {
        let segments = lines::detect(&frame.rgb, &cloud, &cfg.lines);
        align::align(&frame.source.name, &cloud, &normals, &segments, cue, cfg)
            .unwrap_or_else(|e| Alignment::unaligned(e.to_string()))
    } else {
        Alignment::unaligned(
            super::GeometryError::NoDepth {
                frame: frame.source.name.clone(),
                pixels: cloud.points.len(),
            }
            .to_string(),
        )
    };
    let room = RoomExtent::new(&cloud, &alignment);
    FrameAnalysis {
        cloud,
        normals,
        alignment,
        room,
    }
}
