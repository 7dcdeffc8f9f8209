//! support-graph: support relations and semantic scene graphs from RGB-D images.
//!
//! The library is the pipeline and knows nothing of the GUI. Data flows one way:
//! frame -> geometry -> regions -> features -> learn -> support inference -> scene graph ->
//! evaluation, with `pipeline` (one frame through every stage) and `annotate` (authoring
//! ground truth) above them. Each stage has its own module, and each stage's types live in
//! that stage; a module imports only its own layer and those below (ARCHITECTURE.md, enforced
//! by `tests/architecture.rs`).

pub mod annotate;
pub mod eval;
pub mod features;
pub mod frame;
pub mod geometry;
pub mod graph;
pub mod learn;
pub mod pipeline;
pub mod regions;
pub mod support;
pub mod synth;
pub mod util;

use std::path::Path;

/// Opens a dataset by path, as the command line and the viewer take it: `builtin` (the
/// built-in sample of generated rooms), `synth:SEED:COUNT` (generated rooms made on demand;
/// `synth:SEED:COUNT:style=b` in the generator's other style, [`synth::layout::Style`];
/// `:derived=SHARE` reads that share of them with instances derived from their labels, as
/// NYUv2's 40-class label maps are read, [`synth::SynthDataset::with_derived_instances`]),
/// or anything [`frame::open_dataset`] reads.
pub fn open_dataset(path: &Path) -> Result<Box<dyn frame::Dataset>, frame::FrameError> {
    let text = path.to_string_lossy();
    if text == "builtin" {
        return Ok(Box::new(synth::SynthDataset::builtin()));
    }
    if let Some(rest) = text.strip_prefix("synth:") {
        let mut it = rest.split(':');
        let seed = it.next().and_then(|s| s.parse().ok());
        let count = it.next().and_then(|s| s.parse().ok());
        let mut config = synth::SynthConfig::default();
        let mut derived = 0.0;
        for option in it {
            match option.split_once('=') {
                Some(("derived", share)) => match share.parse::<f64>() {
                    Ok(v) if (0.0..=1.0).contains(&v) => derived = v,
                    _ => {
                        return Err(frame::FrameError::Format {
                            path: path.to_path_buf(),
                            message: format!(
                                "derived={share}: expected the share of frames read with derived instances, 0 to 1"
                            ),
                        });
                    }
                },
                Some(("style", name)) => match synth::layout::Style::parse(name) {
                    Some(style) => config.style = style,
                    None => {
                        return Err(frame::FrameError::Format {
                            path: path.to_path_buf(),
                            message: format!("style {name:?}: expected style=default or style=b"),
                        });
                    }
                },
                _ => {
                    return Err(frame::FrameError::Format {
                        path: path.to_path_buf(),
                        message: format!(
                            "{option:?}: expected synth:SEED:COUNT, then style=b or derived=SHARE"
                        ),
                    });
                }
            }
        }
        return match (seed, count) {
            (Some(_), Some(count)) if count > frame::MAX_FRAMES => Err(frame::FrameError::Format {
                path: path.to_path_buf(),
                message: format!(
                    "{count} frames: at most {} generated frames at a time",
                    frame::MAX_FRAMES
                ),
            }),
            (Some(seed), Some(count)) => Ok(Box::new(
                synth::SynthDataset::new(seed, count, config).with_derived_instances(derived),
            )),
            _ => Err(frame::FrameError::Format {
                path: path.to_path_buf(),
                message: "expected synth:SEED:COUNT".into(),
            }),
        };
    }
    frame::open_dataset(path)
}

/// [`open_dataset`] with Silberman et al.'s `support_labels.mat` for a NYUv2 labeled `.mat`
/// ([`frame::open_dataset_with_support`]); `None` behaves as [`open_dataset`].
pub fn open_dataset_with_support(
    path: &Path,
    support: Option<&Path>,
) -> Result<Box<dyn frame::Dataset>, frame::FrameError> {
    match support {
        Some(s) => frame::open_dataset_with_support(path, Some(s)),
        None => open_dataset(path),
    }
}
