//! `support-graph domain-gap`: how far a real dataset's features lie from those of the
//! generated rooms the shipped models are trained on, feature by feature.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use support_graph::eval::domain_gap::{FeatureGap, table_gaps};
use support_graph::features::SUPPORT_FEATURE_NAMES;
use support_graph::features::region::region_feature_names;
use support_graph::features::scene::DESCRIPTOR_LEN;
use support_graph::learn::samples::FrameSamples;
use support_graph::learn::support::all_pairs;
use support_graph::pipeline::PreparedFrame;
use support_graph::util::output::Inputs;

/// Compare a real dataset's region, support-pair and scene features with generated rooms'.
///
/// Support pairs are every ordered pair of regions, as inference reads them.
///
/// Per feature: the standardised mean shift ((real mean - generated mean) / generated sd),
/// the spread ratio, the Kolmogorov-Smirnov distance, the share of real values outside the
/// generated range, and the real median in generated standard deviations. Regions are the
/// label regions (ground-truth segmentation) of both datasets.
///
/// Example: support-graph domain-gap ../shared/nyuv2 --against synth:7:40 --out gap/
#[derive(clap::Args, Debug)]
pub struct DomainGapArgs {
    /// The real dataset (a NYUv2 .mat, the NYUv2 samples, a frame folder).
    pub data: PathBuf,
    /// The training-like dataset to compare with (default: generated rooms as the shipped
    /// models are trained on).
    #[arg(long, default_value = "synth:7:40")]
    pub against: PathBuf,
    /// Only these frames of the real dataset (default: all).
    #[arg(long, value_delimiter = ',')]
    pub frames: Vec<usize>,
    /// Write gaps.json, gaps.csv and one plot per feature (plots/GROUP-NAME.png) here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print every scene descriptor component, not only the ten farthest.
    #[arg(long)]
    pub all: bool,
}

/// The rows of each feature group of a set of frames' samples.
struct Tables {
    region: Vec<Vec<f64>>,
    support: Vec<Vec<f64>>,
    scene: Vec<Vec<f64>>,
}

fn tables(samples: &[(FrameSamples, Vec<[f64; 20]>)]) -> Tables {
    let mut t = Tables {
        region: Vec::new(),
        support: Vec::new(),
        scene: Vec::new(),
    };
    for (s, pairs) in samples {
        t.region
            .extend(s.regions.iter().map(|r| r.features.clone()));
        t.support.extend(pairs.iter().map(|f| f.to_vec()));
        t.scene.extend(
            s.descriptors
                .iter()
                .map(|d| d.values.iter().map(|&v| f64::from(v)).collect()),
        );
    }
    t
}

/// The names of a scene descriptor's components ([`support_graph::features::scene`]): the
/// grey and depth gradient histograms (4 cells of 8 orientations each), the patch's mean
/// Lab and its height, horizontal share and vertical share.
fn descriptor_names() -> Vec<String> {
    let mut names = Vec::with_capacity(DESCRIPTOR_LEN);
    for image in ["grey", "depth"] {
        for cell in 0..4 {
            for o in 0..8 {
                names.push(format!("{image}_hog_c{cell}_o{o}"));
            }
        }
    }
    for n in [
        "lab_l",
        "lab_a",
        "lab_b",
        "height",
        "horizontal_share",
        "vertical_share",
    ] {
        names.push(n.to_owned());
    }
    names
}

/// Each frame's samples (region features, scene descriptors) and the features of all its
/// ordered region pairs.
fn samples_of(
    path: &std::path::Path,
    frames: &[usize],
    what: &str,
) -> Result<Vec<(FrameSamples, Vec<[f64; 20]>)>> {
    let dataset =
        support_graph::open_dataset(path).with_context(|| format!("opening {}", path.display()))?;
    let indices = super::frame_list(frames, dataset.len())?;
    let bar = super::common::progress_bar(indices.len(), &format!("preparing {what}"));
    let all = support_graph::util::parallel_map(indices.len(), 0, |k| {
        let r = PreparedFrame::load(dataset.as_ref(), indices[k])
            .map(|(f, _)| (FrameSamples::new(&f), all_pairs(&f)));
        bar.inc(1);
        r
    });
    bar.finish_and_clear();
    if all.len() != indices.len() {
        anyhow::bail!("a worker thread panicked while preparing frames");
    }
    if all.is_empty() {
        anyhow::bail!("{}: no frame to compare ({what})", path.display());
    }
    all.into_iter()
        .collect::<Result<Vec<_>, _>>()
        .with_context(|| format!("reading the features of {}", path.display()))
}

fn fmt(v: f64, decimals: usize) -> String {
    if v.is_finite() {
        format!("{v:.decimals$}")
    } else {
        "-".into()
    }
}

fn print_rows(title: &str, rows: &[&FeatureGap]) -> Result<()> {
    outln!("\n{title}");
    outln!(
        "{:<32} {:>9} {:>9} {:>9} {:>9} {:>7} {:>7} {:>8}",
        "feature",
        "gen mean",
        "gen sd",
        "real med",
        "shift sd",
        "spread",
        "KS",
        "outside"
    );
    for g in rows {
        let far = if g.median_offset.abs() > 1.0 {
            " *"
        } else {
            ""
        };
        outln!(
            "{:<32} {:>9} {:>9} {:>9} {:>9} {:>7} {:>7} {:>8}{far}",
            g.name,
            fmt(g.reference.mean, 3),
            fmt(g.reference.std, 3),
            fmt(g.real.median, 3),
            fmt(g.median_offset, 2),
            fmt(g.spread_ratio, 2),
            fmt(g.ks, 2),
            fmt(g.outside, 2),
        );
    }
    Ok(())
}

/// `support-graph domain-gap`.
pub fn run(a: &DomainGapArgs) -> Result<()> {
    let mut inputs = Inputs::new();
    inputs.add([&a.data, &a.against]);
    if let Some(out) = &a.out {
        inputs.check(out)?;
    }
    let real = samples_of(&a.data, &a.frames, "the real frames")?;
    let reference = samples_of(&a.against, &[], "the generated rooms")?;
    let (r, g) = (tables(&real), tables(&reference));
    let mut gaps = table_gaps(&region_feature_names(), "region", &g.region, &r.region);
    let support_names: Vec<String> = SUPPORT_FEATURE_NAMES
        .iter()
        .map(|s| (*s).to_owned())
        .collect();
    gaps.extend(table_gaps(
        &support_names,
        "support",
        &g.support,
        &r.support,
    ));
    let scene = table_gaps(&descriptor_names(), "scene", &g.scene, &r.scene);
    outln!(
        "domain gap of {} ({} frames: {} regions, {} support pairs, {} scene descriptors) against {} ({} frames: {} regions, {} pairs, {} descriptors)",
        a.data.display(),
        real.len(),
        r.region.len(),
        r.support.len(),
        r.scene.len(),
        a.against.display(),
        reference.len(),
        g.region.len(),
        g.support.len(),
        g.scene.len()
    );
    outln!(
        "shift sd: the real median in generated standard deviations (* beyond 1, the aim); spread: real sd / generated sd; outside: share of real values outside the generated range"
    );
    let group =
        |name: &str| -> Vec<&FeatureGap> { gaps.iter().filter(|g| g.group == name).collect() };
    print_rows(
        "region features (the class classifier P_C):",
        &group("region"),
    )?;
    print_rows("support-pair features (D_SP):", &group("support"))?;
    let mut far: Vec<&FeatureGap> = scene.iter().collect();
    if !a.all {
        far.sort_by(|x, y| {
            y.median_offset
                .abs()
                .total_cmp(&x.median_offset.abs())
                .then_with(|| x.name.cmp(&y.name))
        });
        far.truncate(10);
    }
    print_rows(
        if a.all {
            "scene descriptor components (D_SC):"
        } else {
            "scene descriptor components (D_SC), the ten farthest (--all for every one):"
        },
        &far,
    )?;
    let all: Vec<&FeatureGap> = gaps.iter().chain(&scene).collect();
    let beyond = all.iter().filter(|g| g.median_offset.abs() > 1.0).count();
    outln!(
        "\n{beyond} of {} features have a real median more than one generated sd from the generated mean",
        all.len()
    );
    if let Some(out) = &a.out {
        write_outputs(out, &all, &g, &r)?;
    }
    Ok(())
}

fn write_outputs(
    out: &std::path::Path,
    all: &[&FeatureGap],
    reference: &Tables,
    real: &Tables,
) -> Result<()> {
    let plots = out.join("plots");
    std::fs::create_dir_all(&plots).with_context(|| format!("creating {}", plots.display()))?;
    let json = serde_json::to_vec_pretty(all)?;
    support_graph::util::output::write_bytes(&out.join("gaps.json"), &json)?;
    let mut csv = String::from(
        "group,feature,gen_mean,gen_sd,gen_min,gen_max,real_mean,real_sd,real_median,mean_shift,median_offset,spread_ratio,ks,outside\n",
    );
    for g in all {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            g.group,
            g.name,
            g.reference.mean,
            g.reference.std,
            g.reference.min,
            g.reference.max,
            g.real.mean,
            g.real.std,
            g.real.median,
            g.mean_shift,
            g.median_offset,
            g.spread_ratio,
            g.ks,
            g.outside
        );
    }
    support_graph::util::output::write_bytes(&out.join("gaps.csv"), csv.as_bytes())?;
    let names = |group: &str| -> Vec<&FeatureGap> {
        all.iter().copied().filter(|g| g.group == group).collect()
    };
    for (group, rows_g, rows_r) in [
        ("region", &reference.region, &real.region),
        ("support", &reference.support, &real.support),
        ("scene", &reference.scene, &real.scene),
    ] {
        for (k, g) in names(group).iter().enumerate() {
            let col = |rows: &[Vec<f64>]| -> Vec<f64> {
                rows.iter().filter_map(|r| r.get(k).copied()).collect()
            };
            let path = plots.join(format!("{group}-{}.png", g.name));
            support_graph::eval::plots::two_histograms(
                &path,
                &format!(
                    "{} ({group}): shift {} sd, KS {}",
                    g.name,
                    fmt(g.median_offset, 2),
                    fmt(g.ks, 2)
                ),
                &col(rows_g),
                &col(rows_r),
                40,
            )?;
        }
    }
    outln!(
        "wrote {}, {} and {} plots under {}",
        out.join("gaps.json").display(),
        out.join("gaps.csv").display(),
        all.len(),
        plots.display()
    );
    Ok(())
}
