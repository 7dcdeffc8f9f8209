//! `support-graph assets`: rebuilds what `assets/` ships, so anyone can reproduce it.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Subcommand;
use support_graph::frame::classes::{ClassList, Nyu894Class, NyuSceneType};
use support_graph::frame::matlab;

/// Rebuild the files shipped in assets/.
///
/// Example: support-graph assets classes --nyu ../shared/nyuv2 --out assets/classes.json
#[derive(clap::Args, Debug)]
pub struct AssetsArgs {
    #[command(subcommand)]
    pub what: AssetsCommand,
}

/// `support-graph assets`.
pub fn assets(a: AssetsArgs) -> Result<()> {
    run(a.what)
}

#[derive(Subcommand, Debug)]
pub enum AssetsCommand {
    /// Write the class list: the working classes, NYUv2's 40 and 894 classes, scene types.
    ///
    /// The 894 names and their 40-class mapping come from classMapping40.mat, the scene type
    /// mapping from sceneMapping10.mat, both found under --nyu.
    ///
    /// Example: support-graph assets classes --nyu ../shared/nyuv2 --out assets/classes.json
    Classes {
        /// The NYUv2 metadata folder (holding h-0-0-nyuv2-meta-data and s-gupta-rgbd).
        #[arg(long)]
        nyu: PathBuf,
        #[arg(long, default_value = "assets/classes.json")]
        out: PathBuf,
    },
    /// Write the JSON Schema of `*.graph.json`.
    ///
    /// Example: support-graph assets graph-schema --out assets/graph.schema.json
    GraphSchema {
        #[arg(long, default_value = "assets/graph.schema.json")]
        out: PathBuf,
    },
}

fn run(command: AssetsCommand) -> Result<()> {
    match command {
        AssetsCommand::GraphSchema { out } => {
            let text =
                serde_json::to_string_pretty(&support_graph::graph::schema::graph_schema())? + "\n";
            support_graph::util::write_atomic(&out, text.as_bytes())
                .with_context(|| format!("writing {}", out.display()))?;
            outln!("wrote {}", out.display());
            Ok(())
        }
        AssetsCommand::Classes { nyu, out } => {
            let mut inputs = support_graph::util::output::Inputs::new();
            inputs.add([nyu.join(MAP40), nyu.join(SCENE_MAPPING)]);
            inputs.check(&out)?;
            let list = build_class_list(&nyu)?;
            let text = serde_json::to_string_pretty(&list)? + "\n";
            support_graph::util::write_atomic(&out, text.as_bytes())
                .with_context(|| format!("writing {}", out.display()))?;
            outln!(
                "wrote {}: {} working classes, {} NYUv2 40-classes, {} NYUv2 names, {} scene types",
                out.display(),
                list.working.len(),
                list.nyu40.len(),
                list.nyu894.len(),
                list.scene_types.len()
            );
            Ok(())
        }
    }
}

/// The class mapping and the scene mapping under `--nyu`.
const MAP40: &str = "h-0-0-nyuv2-meta-data/classMapping40.mat";
const SCENE_MAPPING: &str = "s-gupta-rgbd/data/benchmarkData/metadata/sceneMapping10.mat";

/// Builds the class list from the code tables and NYUv2's mapping files under `nyu`.
pub fn build_class_list(nyu: &Path) -> Result<ClassList> {
    let map40 = nyu.join(MAP40);
    let vars = matlab::read_all(&map40)?;
    let get = |name: &str| {
        vars.iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v)
            .with_context(|| format!("{}: no variable '{name}'", map40.display()))
    };
    let names = get("allClassName")?
        .cell_texts()
        .with_context(|| format!("{}: allClassName is not a cell of char", map40.display()))?;
    let ids = get("mapClass")?
        .numbers()
        .with_context(|| format!("{}: mapClass is not numeric", map40.display()))?
        .to_vec();
    if names.len() != ids.len() {
        bail!(
            "{}: {} names but {} mapping entries",
            map40.display(),
            names.len(),
            ids.len()
        );
    }
    let class40 = get("className")?
        .cell_texts()
        .with_context(|| format!("{}: className is not a cell of char", map40.display()))?;
    let code: Vec<&str> = support_graph::frame::classes::NYU40
        .iter()
        .map(|(n, _, _)| *n)
        .collect();
    if class40 != code {
        bail!(
            "{}: its 40 class names {class40:?} differ from the program's table",
            map40.display()
        );
    }
    let supers = get("mapToNYUSuperClass")?
        .numbers()
        .with_context(|| format!("{}: mapToNYUSuperClass is not numeric", map40.display()))?;
    let mut mismatches = Vec::new();
    for ((name, structure, _), &s) in support_graph::frame::classes::NYU40.iter().zip(supers) {
        use support_graph::frame::classes::StructureClass as S;
        let theirs = match s as u8 {
            1 => S::Floor,
            2 => S::Structure,
            3 => S::Furniture,
            _ => S::Prop,
        };
        if theirs != *structure {
            mismatches.push(format!(
                "'{name}' is {theirs:?}, the table says {structure:?}"
            ));
        }
    }
    if !mismatches.is_empty() {
        bail!(
            "{}: structure classes differ from the program's table: {}",
            map40.display(),
            mismatches.join("; ")
        );
    }
    let nyu894 = names
        .into_iter()
        .zip(ids)
        .enumerate()
        .map(|(i, (name, id))| Nyu894Class {
            id: i as u16 + 1,
            name,
            nyu40: id as u16,
        })
        .collect();
    let scene_path = nyu.join(SCENE_MAPPING);
    let scene_vars = matlab::read_all(&scene_path)?;
    let sget = |name: &str| {
        scene_vars
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v)
            .with_context(|| format!("{}: no variable '{name}'", scene_path.display()))
    };
    let all = sget("allSceneName")?.cell_texts().with_context(|| {
        format!(
            "{}: allSceneName is not a cell of char",
            scene_path.display()
        )
    })?;
    let ten = sget("sceneName")?
        .cell_texts()
        .with_context(|| format!("{}: sceneName is not a cell of char", scene_path.display()))?;
    let map = sget("mapScene")?
        .numbers()
        .with_context(|| format!("{}: mapScene is not numeric", scene_path.display()))?
        .to_vec();
    let program: Vec<String> = support_graph::frame::classes::SCENE_TYPES
        .iter()
        .map(|s| (*s).to_owned())
        .collect();
    let mut nyu_scene_types = Vec::new();
    for (name, m) in all.iter().zip(map) {
        let ten_name = ten.get((m as usize).saturating_sub(1)).with_context(|| {
            format!("{}: mapScene value {m} out of range", scene_path.display())
        })?;
        let idx = program
            .iter()
            .position(|p| p == ten_name)
            .unwrap_or(program.len() - 1);
        nyu_scene_types.push(NyuSceneType {
            name: name.clone(),
            scene_type: idx,
        });
    }
    Ok(ClassList::from_tables(nyu894, nyu_scene_types))
}
