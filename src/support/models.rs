//! The five learned inputs of the energy, loaded together.

use std::path::{Path, PathBuf};

use crate::learn::classes::ClassClassifier;
use crate::learn::colours::ColourClassifier;
use crate::learn::priors::Priors;
use crate::learn::scenes::SceneClassifier;
use crate::learn::support::SupportClassifier;
use crate::learn::{LearnError, ModelFile, ModelKind};

/// D_SP, P_C, D_SC, the priors and the colour classifier.
#[derive(Clone, Debug)]
pub struct Models {
    pub support: SupportClassifier,
    pub classes: ClassClassifier,
    pub scenes: SceneClassifier,
    pub priors: Priors,
    pub colours: ColourClassifier,
}

/// The folder of the shipped models: `assets/` of the source tree this binary was built
/// from, or `SUPPORT_GRAPH_ASSETS` where set.
#[must_use]
pub fn assets_dir() -> PathBuf {
    std::env::var_os("SUPPORT_GRAPH_ASSETS").map_or_else(
        || PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/assets")),
        PathBuf::from,
    )
}

impl Models {
    /// Loads `KIND-model.json` for each of the five kinds
    /// (the model files `support-graph train all --out DIR` writes) from a folder, checking
    /// each model's version, class list and sizes.
    pub fn load(dir: &Path) -> Result<Self, LearnError> {
        Self::from_texts(dir, |kind| {
            let path = dir.join(kind.asset_file());
            crate::util::output::read_regular_string(&path).map_err(|e| LearnError::Model {
                path,
                message: e.to_string(),
            })
        })
    }

    /// The five models from their files' texts, as [`Self::load`] reads them (`text` gives
    /// a kind's `KIND-model.json`; errors name that file in `dir`), for a program that
    /// carries the model files in itself (the Python extension's wheel).
    pub fn from_texts(
        dir: &Path,
        text: impl Fn(ModelKind) -> Result<String, LearnError>,
    ) -> Result<Self, LearnError> {
        // A model that reads but does not hold together: the error names its file.
        let named = |kind: ModelKind, e: &LearnError| LearnError::Model {
            path: dir.join(kind.asset_file()),
            message: e.to_string(),
        };
        let support = ModelFile::<SupportClassifier>::parse(
            &text(ModelKind::Support)?,
            &dir.join(ModelKind::Support.asset_file()),
            ModelKind::Support,
        )?
        .model;
        support.check().map_err(|e| named(ModelKind::Support, &e))?;
        let classes = ModelFile::<ClassClassifier>::parse(
            &text(ModelKind::Classes)?,
            &dir.join(ModelKind::Classes.asset_file()),
            ModelKind::Classes,
        )?
        .model;
        classes.check().map_err(|e| named(ModelKind::Classes, &e))?;
        let scenes = ModelFile::<SceneClassifier>::parse(
            &text(ModelKind::Scenes)?,
            &dir.join(ModelKind::Scenes.asset_file()),
            ModelKind::Scenes,
        )?
        .model;
        scenes.check().map_err(|e| named(ModelKind::Scenes, &e))?;
        let priors = ModelFile::<Priors>::parse(
            &text(ModelKind::Priors)?,
            &dir.join(ModelKind::Priors.asset_file()),
            ModelKind::Priors,
        )?
        .model;
        priors.check().map_err(|e| named(ModelKind::Priors, &e))?;
        let colours = ModelFile::<ColourClassifier>::parse(
            &text(ModelKind::Colours)?,
            &dir.join(ModelKind::Colours.asset_file()),
            ModelKind::Colours,
        )?
        .model;
        colours.check().map_err(|e| named(ModelKind::Colours, &e))?;
        Ok(Self {
            support,
            classes,
            scenes,
            priors,
            colours,
        })
    }

    /// The shipped defaults ([`assets_dir`]).
    pub fn shipped() -> Result<Self, LearnError> {
        Self::load(&assets_dir())
    }
}
