//! The `support-graph` command line: a thin layer over the library (and, later, the GUI).

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

#[cfg(feature = "gui")]
mod app;
mod cli;

/// Support relations and semantic scene graphs from RGB-D images of indoor rooms.
///
/// With no subcommand, opens the viewer on the built-in sample.
#[derive(Parser, Debug)]
#[command(name = "support-graph", version, about, long_about = None)]
struct Args {
    #[command(subcommand)]
    command: Option<Command>,
    /// The longest frame side (pixels) readers accept; larger declared sizes are refused
    /// before their pixels are read.
    #[arg(long, global = true, default_value_t = support_graph::frame::DEFAULT_MAX_FRAME_SIDE,
          value_parser = clap::value_parser!(u32).range(1..))]
    max_frame_side: u32,
}

/// The subcommands; each one's arguments (and help text) live beside its code in `src/cli/`.
#[derive(Subcommand, Debug)]
enum Command {
    Info(cli::info::InfoArgs),
    Assets(cli::assets::AssetsArgs),
    Generate(cli::generate::GenerateArgs),
    Snapshot(cli::snapshot::SnapshotArgs),
    Align(cli::align::AlignArgs),
    AlignAccuracy(cli::align::AlignAccuracyArgs),
    Regions(cli::regions::RegionsArgs),
    RegionsAccuracy(cli::regions::RegionsAccuracyArgs),
    DomainGap(cli::domain_gap::DomainGapArgs),
    ClassAccuracy(cli::class_accuracy::ClassAccuracyArgs),
    AnnotationCost(cli::annotation_cost::AnnotationCostArgs),
    /// Compare predicted scene graphs with ground-truth ones (folders of *.graph.json).
    Eval(cli::eval::EvalArgs),
    /// The paper's Tables 2 and 3 and the time per stage on a dataset with support ground truth.
    Benchmark(cli::benchmark::BenchmarkArgs),
    /// One frame's scene graph: print its adjacency matrix, write JSON, DOT, CSV, VG JSON.
    Graph(cli::graph::GraphArgs),
    /// Every frame's scene graph in one bundle file.
    Export(cli::graph::ExportArgs),
    Gui(cli::gui::GuiArgs),
    #[cfg(feature = "gui")]
    Render(cli::gui::RenderArgs),
    /// Time an annotator's wait: one edit shown, then inference again with the edit held.
    ///
    /// Example: support-graph edit-bench synth:5000:40
    EditBench(cli::annotate::EditBenchArgs),
    /// Infer supporters, support types and classes of every region (the paper's energy).
    Infer(cli::infer::InferArgs),
    /// Search the energy's weights on validation frames and write the chosen configuration.
    Tune(cli::infer::TuneArgs),
    /// Train a learned part on annotated frames (held-out split: every fifth frame).
    Train(cli::train::TrainArgs),
    Annotations(cli::annotations::AnnotationsArgs),
    AnnotationCurve(cli::annotation_curve::AnnotationCurveArgs),
    Load(cli::info::LoadArgs),
}

fn main() -> std::process::ExitCode {
    match run().and_then(|()| Ok(cli::flush_stdout()?)) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        // The reader of the output went away (`| head`): a quiet end, as Unix tools make.
        Err(e) if cli::is_broken_pipe(&e) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // Never a panic where standard error is closed (`2>&-`): there is nowhere left to
            // say it.
            use std::io::Write as _;
            let _ = writeln!(std::io::stderr().lock(), "Error: {}", error_report(&e));
            std::process::ExitCode::FAILURE
        }
    }
}

/// The error and its causes, each said once: a cause whose text the message before it
/// already holds (an error that names its source in its own message) is not repeated.
fn error_report(e: &anyhow::Error) -> String {
    let mut out = e.to_string();
    let mut before = out.clone();
    for cause in e.chain().skip(1) {
        let text = cause.to_string();
        if !before.contains(&text) {
            out.push_str("\n  caused by: ");
            out.push_str(&text);
        }
        before = text;
    }
    out
}

fn run() -> Result<()> {
    let args = Args::parse();
    // SIGINT, SIGTERM or SIGHUP: the temporary files being written are removed, then the
    // program ends with status 130 (killed outright, SIGKILL, the next write to the folder
    // removes them).
    ctrlc::set_handler(|| {
        support_graph::util::remove_in_flight();
        std::process::exit(130);
    })
    .context("installing the handler for SIGINT and SIGTERM")?;
    support_graph::frame::set_max_frame_side(args.max_frame_side);
    let Some(command) = args.command else {
        return cli::gui::gui(cli::gui::GuiArgs::default());
    };
    match command {
        Command::Info(a) => cli::info::info(&a),
        Command::Assets(a) => cli::assets::assets(a),
        Command::Generate(a) => cli::generate::run(&a),
        Command::Snapshot(a) => cli::snapshot::snapshot(&a),
        Command::Align(a) => cli::align::align(&a),
        Command::AlignAccuracy(a) => cli::align::align_accuracy(&a),
        Command::Regions(a) => cli::regions::run(&a),
        Command::RegionsAccuracy(a) => cli::regions::regions_accuracy(&a),
        Command::DomainGap(a) => cli::domain_gap::run(&a),
        Command::ClassAccuracy(a) => cli::class_accuracy::run(&a),
        Command::AnnotationCost(a) => cli::annotation_cost::run(&a),
        Command::Eval(a) => cli::eval::eval(&a),
        Command::Benchmark(a) => cli::benchmark::benchmark(&a),
        Command::Graph(a) => cli::graph::run(&a),
        Command::Export(a) => cli::graph::export(&a),
        Command::Gui(a) => cli::gui::gui(a),
        #[cfg(feature = "gui")]
        Command::Render(a) => cli::gui::render(&a),
        Command::EditBench(a) => cli::annotate::run(&a),
        Command::Infer(a) => cli::infer::run(&a),
        Command::Tune(a) => cli::infer::tune(&a),
        Command::Train(a) => cli::train::run(&a),
        Command::Annotations(a) => cli::annotations::run(&a),
        Command::AnnotationCurve(a) => cli::annotation_curve::run(&a),
        Command::Load(a) => cli::info::load(&a),
    }
}
