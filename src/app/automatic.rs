//! Frames without labels (a user's own capture, a folder frame with no label image): the
//! viewer shows the automatic class-agnostic segmentation ([`support_graph::regions::segment`])
//! so that they can be inferred and annotated like labelled frames.

use support_graph::regions::PreparedFrame;

/// `f` as it is when it has label regions; otherwise with the automatic regions (and the
/// geometry they were found with: the room aligned without a label cue), every supporter
/// unknown. The segmentation is deterministic, so an annotation saved over these regions
/// names the same regions when the frame is opened again.
pub fn with_automatic_regions(mut f: PreparedFrame) -> PreparedFrame {
    if !f.regions.is_empty() || f.frame.labels.is_some() {
        return f;
    }
    f.use_automatic();
    f
}

#[cfg(test)]
mod tests {
    use super::*;
    use support_graph::regions::RegionSource;
    use support_graph::regions::truth::RegionSupporter;

    #[test]
    fn a_frame_without_labels_gets_the_automatic_regions() {
        let labelled =
            support_graph::synth::generate(4100, 0, &support_graph::synth::SynthConfig::default())
                .frame;
        let mut bare = labelled.clone();
        bare.labels = None;
        bare.instances = None;
        let f = with_automatic_regions(PreparedFrame::prepare(0, bare, None));
        assert!(f.regions.len() > 5, "{} regions", f.regions.len());
        assert!(
            f.regions
                .iter()
                .all(|r| r.source == RegionSource::Segmentation)
        );
        assert_eq!(f.supporters.len(), f.regions.len());
        assert_eq!(f.colours.len(), f.regions.len());
        assert!(f.supporters.iter().all(|s| *s == RegionSupporter::Unknown));
        // A labelled frame keeps its label regions.
        let g = with_automatic_regions(PreparedFrame::prepare(0, labelled, None));
        assert!(g.regions.iter().all(|r| r.source == RegionSource::Labels));
    }
}
