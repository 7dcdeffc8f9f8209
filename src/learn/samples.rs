//! Everything the trainers read of one frame ([`FrameSamples`]), computed from a
//! [`PreparedFrame`] in one place, so that training keeps the samples and drops the frame
//! (about 16 MB of image, depth, point cloud, normals and region pixels) as soon as it is
//! read. Samples are saved per frame (CBOR, versioned) for a run that resumes.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::features::colour::colour_features;
use crate::features::region::region_features_with_colour;
use crate::features::scene::{DESCRIPTOR_LEN, Descriptor, dense_descriptors};
use crate::frame::Dataset;
use crate::regions::truth::RegionSupporter;
use crate::util::progress::{OnProgress, Progress};

use super::LearnError;
use crate::regions::PreparedFrame;

/// The schema version of [`FrameSamples`]: bump it whenever what the samples hold or how
/// they are computed changes, so that cached samples of an older build are recomputed.
pub const SAMPLES_VERSION: u32 = 4;

/// What the trainers read of one region.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RegionSamples {
    /// The region's working class from the labels (0: unknown); the class classifier's label
    /// is `class - 1`.
    pub class: u16,
    /// Its ground-truth supporter (what the priors' P_SP counts).
    pub supporter: RegionSupporter,
    /// The region features of [`crate::features::region`] (P_C's input).
    pub features: Vec<f64>,
    /// The region's own class scores, where it has them ([`crate::regions::Region::has_class_scores`]:
    /// label regions carry their true class), which P_C takes as they are.
    pub class_scores: Option<Vec<f32>>,
    /// Its CIELAB colour statistics ([`colour_features`]), the colour attribute's input.
    pub colour_features: [f64; 17],
    /// Its annotated colour (index into the class list's colours).
    pub colour: Option<usize>,
}

/// Everything the five trainers read of one frame.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FrameSamples {
    /// [`SAMPLES_VERSION`] of the build that computed them.
    pub version: u32,
    /// The frame's position in its dataset.
    pub index: usize,
    /// The frame's scene type (index into the class list's scene types), if known.
    pub scene_type: Option<usize>,
    /// The working classes of the frame's label map (ids > 0, ascending), if it has labels:
    /// what P(class | scene) counts.
    pub label_classes: Option<Vec<u16>>,
    /// Every labelled (region, candidate supporter) pair: D_SP's features and label
    /// ([`super::pairs::frame_pairs`]).
    pub support_pairs: Vec<([f64; 20], usize)>,
    /// Per region (by id).
    pub regions: Vec<RegionSamples>,
    /// The dense scene descriptors (D_SC's input), for frames with a scene type; empty
    /// otherwise. The largest part of the samples: 266 descriptors of 70 values per frame.
    #[serde(with = "descriptors_serde")]
    pub descriptors: Vec<Descriptor>,
}

impl FrameSamples {
    /// The samples of an annotated frame.
    #[must_use]
    pub fn new(f: &PreparedFrame) -> Self {
        let regions = f
            .regions
            .iter()
            .zip(&f.supporters)
            .zip(&f.colours)
            .map(|((r, &supporter), &colour)| {
                let colour_stats = colour_features(&f.frame, &r.pixels);
                RegionSamples {
                    class: r.class,
                    supporter,
                    features: region_features_with_colour(
                        &f.frame,
                        &f.analysis.normals,
                        &f.analysis.alignment,
                        &f.analysis.room,
                        r,
                        &colour_stats,
                    ),
                    class_scores: r.has_class_scores().then(|| r.class_probs.clone()),
                    colour_features: colour_stats,
                    colour,
                }
            })
            .collect();
        let descriptors = if f.frame.scene_type.is_some() {
            dense_descriptors(&f.frame, &f.analysis)
        } else {
            Vec::new()
        };
        Self {
            version: SAMPLES_VERSION,
            index: f.index,
            scene_type: f.frame.scene_type,
            label_classes: f.frame.labels.as_ref().map(|l| {
                let set: BTreeSet<u16> = l.values.iter().copied().filter(|&c| c > 0).collect();
                set.into_iter().collect()
            }),
            support_pairs: super::pairs::frame_pairs(f),
            regions,
            descriptors,
        }
    }

    /// Whether some region's support is annotated.
    #[must_use]
    pub fn has_support_annotation(&self) -> bool {
        self.regions
            .iter()
            .any(|r| r.supporter != RegionSupporter::Unknown)
    }

    /// Bytes the samples take in memory (heap and inline), roughly.
    #[must_use]
    pub fn memory_bytes(&self) -> usize {
        let region = |r: &RegionSamples| {
            std::mem::size_of::<RegionSamples>()
                + r.features.len() * 8
                + r.class_scores.as_ref().map_or(0, |s| s.len() * 4)
        };
        std::mem::size_of::<Self>()
            + self.label_classes.as_ref().map_or(0, |c| c.len() * 2)
            + self.support_pairs.len() * std::mem::size_of::<([f64; 20], usize)>()
            + self.regions.iter().map(region).sum::<usize>()
            + self.descriptors_bytes()
    }

    /// Bytes the scene descriptors take in memory.
    #[must_use]
    pub fn descriptors_bytes(&self) -> usize {
        self.descriptors.len() * std::mem::size_of::<Descriptor>()
    }

    /// The samples as saved (CBOR).
    pub fn to_bytes(&self) -> Result<Vec<u8>, LearnError> {
        let mut out = Vec::new();
        ciborium::into_writer(self, &mut out)
            .map_err(|e| LearnError::Invalid(format!("encoding frame samples: {e}")))?;
        Ok(out)
    }

    /// Samples from their saved form, refusing another version; `path` names the file in errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, LearnError> {
        #[derive(Deserialize)]
        struct Head {
            version: u32,
        }
        let err = |message: String| LearnError::Model {
            path: path.to_path_buf(),
            message,
        };
        let head: Head = ciborium::from_reader(bytes)
            .map_err(|e| err(format!("not a frame samples file: {e}")))?;
        if head.version != SAMPLES_VERSION {
            return Err(err(format!(
                "frame samples version {}, but this build reads version {SAMPLES_VERSION}",
                head.version
            )));
        }
        ciborium::from_reader(bytes).map_err(|e| err(format!("invalid frame samples: {e}")))
    }

    /// Writes the samples atomically.
    pub fn save(&self, path: &Path) -> Result<(), LearnError> {
        crate::util::write_atomic(path, &self.to_bytes()?).map_err(|e| LearnError::Model {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    }

    /// Reads samples saved by [`Self::save`].
    pub fn load(path: &Path) -> Result<Self, LearnError> {
        let bytes = std::fs::read(path).map_err(|e| LearnError::Model {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Self::from_bytes(&bytes, path)
    }
}

/// The samples of annotated frames already in memory, in order.
#[must_use]
pub fn samples_of(frames: &[PreparedFrame]) -> Vec<FrameSamples> {
    frames.iter().map(FrameSamples::new).collect()
}

/// The file of frame `index`'s samples in a cache folder.
#[must_use]
pub fn cache_file(cache: &Path, index: usize) -> PathBuf {
    cache.join(format!("frame-{index:05}.samples"))
}

/// Makes a cache folder this dataset's: where its `dataset.key` is missing or names
/// another fingerprint, every samples file in it is removed before the key is written.
fn claim_cache(dir: &Path, key: &str) -> Result<(), LearnError> {
    let key_file = dir.join("dataset.key");
    let err = |path: &Path, e: std::io::Error| LearnError::Model {
        path: path.to_path_buf(),
        message: format!("the samples cache: {e}"),
    };
    if std::fs::read_to_string(&key_file).is_ok_and(|k| k.trim() == key) {
        return Ok(());
    }
    let entries = std::fs::read_dir(dir).map_err(|e| err(dir, e))?;
    for e in entries {
        let p = e.map_err(|e| err(dir, e))?.path();
        // Only the files `cache_file` names (frame-NNNNN.samples), nothing else the folder holds.
        let ours = p.file_name().and_then(|n| n.to_str()).is_some_and(|n| {
            n.strip_prefix("frame-")
                .and_then(|n| n.strip_suffix(".samples"))
                .is_some_and(|k| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()))
        });
        if ours {
            std::fs::remove_file(&p).map_err(|e| err(&p, e))?;
        }
    }
    crate::util::write_atomic(&key_file, format!("{key}\n").as_bytes())
        .map_err(|e| err(&key_file, e))
}

/// The samples of one frame of a dataset: loaded, prepared and reduced to its samples, the
/// frame dropped before returning.
pub fn frame_samples(dataset: &dyn Dataset, index: usize) -> Result<FrameSamples, LearnError> {
    let (f, _) = PreparedFrame::load(dataset, index)?;
    Ok(FrameSamples::new(&f))
}

/// The samples of frames `indices` of a dataset, in that order, prepared on every core one
/// frame at a time per core (peak memory: the samples plus one frame in flight per core).
/// With `cache`, a frame whose samples are in the folder (same version and index) is read
/// from there, never recomputed, and every computed one is saved there (atomically). The
/// folder keeps the dataset's [`crate::frame::dataset::fingerprint`] in `dataset.key`: where
/// it names another dataset (or other versions of its files), the folder's samples are
/// removed first, never taken. `progress` hears of every frame done ([`Progress::Frames`]).
pub fn load_samples(
    dataset: &dyn Dataset,
    indices: &[usize],
    cache: Option<&Path>,
    progress: OnProgress<'_>,
) -> Result<Vec<FrameSamples>, LearnError> {
    if let Some(dir) = cache {
        std::fs::create_dir_all(dir).map_err(|e| LearnError::Model {
            path: dir.to_path_buf(),
            message: format!("creating the samples cache: {e}"),
        })?;
        claim_cache(dir, &crate::frame::dataset::fingerprint(dataset))?;
    }
    let total = indices.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let all = crate::util::parallel_map(total, 0, |k| {
        let index = indices[k];
        let r = match cache {
            Some(dir) => {
                let path = cache_file(dir, index);
                match FrameSamples::load(&path) {
                    Ok(s) if s.index == index => Ok(s),
                    // Missing, of another version or unreadable: computed again.
                    _ => frame_samples(dataset, index).and_then(|s| s.save(&path).map(|()| s)),
                }
            }
            None => frame_samples(dataset, index),
        };
        let done = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress(Progress::Frames { done, total });
        r
    });
    if all.len() != indices.len() {
        return Err(LearnError::Invalid(
            "a worker thread panicked while preparing frames".into(),
        ));
    }
    all.into_iter().collect()
}

/// Saves the descriptors as their positions and one flat list of values (serde has no
/// arrays of 70), and reads them back.
mod descriptors_serde {
    use super::{DESCRIPTOR_LEN, Descriptor};
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    struct Flat {
        positions: Vec<[f64; 2]>,
        values: Vec<f32>,
    }

    pub fn serialize<S: Serializer>(d: &[Descriptor], s: S) -> Result<S::Ok, S::Error> {
        Flat {
            positions: d.iter().map(|d| [d.x, d.y]).collect(),
            values: d.iter().flat_map(|d| d.values).collect(),
        }
        .serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Descriptor>, D::Error> {
        let flat = Flat::deserialize(d)?;
        if flat.values.len() != flat.positions.len() * DESCRIPTOR_LEN {
            return Err(serde::de::Error::custom(format!(
                "{} descriptor values for {} descriptors of {DESCRIPTOR_LEN}",
                flat.values.len(),
                flat.positions.len()
            )));
        }
        Ok(flat
            .positions
            .iter()
            .zip(flat.values.chunks_exact(DESCRIPTOR_LEN))
            .map(|(&[x, y], v)| {
                let mut values = [0.0f32; DESCRIPTOR_LEN];
                values.copy_from_slice(v);
                Descriptor { x, y, values }
            })
            .collect())
    }
}
