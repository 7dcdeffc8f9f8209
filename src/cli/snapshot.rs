//! `support-graph snapshot`: a frame's RGB, colour-mapped depth and labels as PNGs.

use std::path::Path;

use anyhow::{Context, Result};
use support_graph::frame::colour;
use support_graph::util::names::file_stem;
use support_graph::util::output::Inputs;

pub fn run(path: &Path, index: usize, out: &Path) -> Result<()> {
    let dataset = support_graph::open_dataset(path)?;
    let frame = dataset.load(index)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut inputs = Inputs::new();
    inputs.add_dataset(path, dataset.as_ref());
    let name = file_stem(&frame.source.name);
    let save = |img: &image::RgbImage, what: &str| -> Result<()> {
        let p = out.join(format!("{name}-{what}.png"));
        inputs.write_image(&p, &image::DynamicImage::ImageRgb8(img.clone()))?;
        println!("wrote {}", p.display());
        Ok(())
    };
    save(&frame.rgb, "rgb")?;
    save(&colour::depth_image(&frame.depth), "depth")?;
    if let Some(labels) = &frame.labels {
        save(&colour::label_image(labels), "labels")?;
    }
    Ok(())
}
