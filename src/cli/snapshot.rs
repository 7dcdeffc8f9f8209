//! `support-graph snapshot`: a frame's RGB, colour-mapped depth and labels as PNGs.

use std::path::Path;

use anyhow::{Context, Result};
use support_graph::frame::colour;

pub fn run(path: &Path, index: usize, out: &Path) -> Result<()> {
    let dataset = support_graph::open_dataset(path)?;
    let frame = dataset.load(index)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let name = &frame.source.name;
    let save = |img: &image::RgbImage, what: &str| -> Result<()> {
        let p = out.join(format!("{name}-{what}.png"));
        img.save(&p)
            .with_context(|| format!("writing {}", p.display()))?;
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
