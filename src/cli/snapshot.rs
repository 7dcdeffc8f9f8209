//! `support-graph snapshot`: a frame's RGB, colour-mapped depth and labels as PNGs.

use std::path::{Path, PathBuf};

use anyhow::Result;
use support_graph::frame::colour;
use support_graph::util::names::file_stem;
use support_graph::util::output::Inputs;

/// Write a frame's RGB, colour-mapped depth and labels as PNGs (for looking at a frame).
///
/// Example: support-graph snapshot builtin --frame 0 --out screenshots/
#[derive(clap::Args, Debug)]
pub struct SnapshotArgs {
    pub path: PathBuf,
    #[arg(long, default_value_t = 0)]
    pub frame: usize,
    #[arg(long)]
    pub out: PathBuf,
}

/// `support-graph snapshot`.
pub fn snapshot(a: &SnapshotArgs) -> Result<()> {
    run(&a.path, a.frame, &a.out)
}

fn run(path: &Path, index: usize, out: &Path) -> Result<()> {
    let dataset = support_graph::open_dataset(path)?;
    let frame = dataset.load(index)?;
    super::output_folder("--out", out)?;
    let mut inputs = Inputs::new();
    inputs.add_dataset(path, dataset.sources());
    let name = file_stem(&frame.source.name);
    let save = |img: &image::RgbImage, what: &str| -> Result<()> {
        let p = out.join(format!("{name}-{what}.png"));
        inputs.write_image(&p, &image::DynamicImage::ImageRgb8(img.clone()))?;
        outln!("wrote {}", p.display());
        Ok(())
    };
    save(&frame.rgb, "rgb")?;
    save(&colour::depth_image(&frame.depth), "depth")?;
    if let Some(labels) = &frame.labels {
        save(&colour::label_image(labels), "labels")?;
    }
    Ok(())
}
