//! `support-graph annotations DIR [--against DIR2]`: an annotation campaign's progress
//! (frames verified, corrections per frame, time per frame) and the agreement between two
//! annotation folders of the same frames.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use support_graph::annotate::campaign::{Campaign, agreement};
use support_graph::annotate::store::AnnotationFolder;
use support_graph::eval::compare::CompareConfig;
use support_graph::eval::measures::MEASURES_DEFINITION;
use support_graph::eval::support::ACCURACY_DEFINITION;

/// An annotation campaign's progress, and two annotators' agreement.
///
/// Example: support-graph annotations my-annotations/ --against their-annotations/
#[derive(clap::Args, Debug)]
pub struct AnnotationsArgs {
    /// The annotation folder (`gui --annotations DIR`).
    pub dir: PathBuf,
    /// A second annotation folder of the same frames: support accuracy, Cheeger, Spectral
    /// and Naive of DIR's graphs against its graphs.
    #[arg(long)]
    pub against: Option<PathBuf>,
    /// The dataset the frames belong to, for the count of frames left.
    #[arg(long)]
    pub data: Option<PathBuf>,
}

pub fn run(a: &AnnotationsArgs) -> Result<()> {
    if !a.dir.is_dir() {
        bail!("{}: not an annotation folder", a.dir.display());
    }
    let dataset = match &a.data {
        Some(d) => Some(
            support_graph::open_dataset(d).with_context(|| format!("opening {}", d.display()))?,
        ),
        None => None,
    };
    let names: Option<std::collections::BTreeSet<String>> = dataset
        .as_ref()
        .map(|d| d.frames().iter().map(|f| f.name.clone()).collect());
    let (c, left_out) = Campaign::of_frames(&AnnotationFolder::new(&a.dir), names.as_ref())
        .with_context(|| format!("reading {}", a.dir.display()))?;
    let total = dataset.as_ref().map(|d| d.len());
    outln!("{}:", a.dir.display());
    if !left_out.is_empty() {
        outln!(
            "  {} entries of status.json name no frame of the dataset, left out: {}",
            left_out.len(),
            left_out
                .iter()
                .take(10)
                .cloned()
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    match total {
        Some(n) => outln!(
            "  frames verified {} of {n}, edited but not verified {}, not started {}",
            c.verified,
            c.edited,
            n.saturating_sub(c.verified + c.edited)
        ),
        None => outln!(
            "  frames verified {}, edited but not verified {}",
            c.verified,
            c.edited
        ),
    }
    if c.with_stats == 0 {
        outln!("  no annotation statistics recorded yet");
    } else {
        outln!(
            "  corrections per frame ({} frames with statistics, {:.1} objects each): {:.2} = supporter {:.2} + type {:.2} + class {:.2}",
            c.with_stats,
            c.objects,
            c.corrections,
            c.supporter_corrections,
            c.type_corrections,
            c.class_corrections
        );
    }
    match (c.median_seconds, c.mean_seconds) {
        (Some(m), Some(mean)) => outln!(
            "  time from opening to verified: median {m:.0} s, mean {mean:.0} s ({} frames)",
            c.timed
        ),
        _ => outln!("  time from opening to verified: none recorded"),
    }
    if let Some(other) = &a.against {
        if !other.is_dir() {
            bail!("--against {}: not an annotation folder", other.display());
        }
        if let (Ok(x), Ok(y)) = (std::fs::canonicalize(&a.dir), std::fs::canonicalize(other))
            && x == y
        {
            bail!(
                "{} and --against {} are one folder: it would agree with itself",
                a.dir.display(),
                other.display()
            );
        }
        let g = agreement(&a.dir, other, &CompareConfig::default())
            .with_context(|| format!("comparing {} with {}", a.dir.display(), other.display()))?;
        outln!(
            "agreement of {} against {}: {} frames in both ({} verified in both, the others edited or inferred in one), {} only in the first, {} only in the second",
            a.dir.display(),
            other.display(),
            g.frames,
            g.verified_both,
            g.only_first.len(),
            g.only_second.len()
        );
        for u in g
            .unreadable
            .iter()
            .chain(&g.other_index)
            .chain(&g.inconsistent)
        {
            outln!("  left out: {u}");
        }
        for d in &g.other_dataset {
            outln!("  warning: {d}: check that they are one frame");
        }
        if g.frames == 0 {
            bail!(
                "no frame to compare: {} and --against {} share no frame's graph{}",
                a.dir.display(),
                other.display(),
                if g.other_index.is_empty() {
                    String::new()
                } else {
                    format!(
                        " ({} names are of other frames in the two folders)",
                        g.other_index.len()
                    )
                }
            );
        }
        outln!(
            "  support accuracy {:.3}, with type {:.3} ({} objects; {ACCURACY_DEFINITION})",
            g.support.accuracy(),
            g.support.accuracy_with_type(),
            g.support.objects
        );
        outln!(
            "  Cheeger {:.4}, Spectral {:.4}, Naive {:.4} (means; {MEASURES_DEFINITION})",
            g.cheeger,
            g.spectral,
            g.naive
        );
    }
    Ok(())
}
