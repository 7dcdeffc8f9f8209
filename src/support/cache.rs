//! What inference computes of a frame's regions that an annotator's edit leaves as it was:
//! each region's features (its class features with the colour statistics) and the support
//! features F_SP(i, j) of each pair. A supporter set by hand, a flipped type or a class set
//! by hand keeps every region's pixels, so inference again after such an edit only rebuilds
//! the costs and solves the LP; a merge, a drawn object or a deletion makes new regions,
//! whose features are computed (and kept) then.
//!
//! A region is known by its pixels: the same pixels of the same frame give the same points,
//! hulls and heights, and so the same features. The neighbour feature R2 depends on region
//! ids, which a merge renumbers, so it is never taken from the cache.

use std::collections::HashMap;

use crate::regions::Region;

/// The class features and colour statistics of one region, by its pixels.
struct CachedRegion {
    pixels: Vec<u32>,
    features: Vec<f64>,
    colour: [f64; 17],
}

/// Features of one frame's regions and region pairs, kept between inferences.
#[derive(Default)]
pub struct FeatureCache {
    /// The frame the features belong to (source name and index).
    frame: Option<(String, usize)>,
    /// Regions by a cheap key (pixel count, first, middle and last pixel); the pixels
    /// themselves decide.
    by_key: HashMap<(usize, u32, u32, u32), Vec<usize>>,
    regions: Vec<CachedRegion>,
    /// F_SP(i, j) by the cached regions' indices, (supported, supporter).
    pairs: HashMap<(usize, usize), [f64; 20]>,
    hits: usize,
    misses: usize,
}

/// A region's place in a [`FeatureCache`], valid until the cache turns to another frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct CachedId(usize);

impl FeatureCache {
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Forgets everything unless it holds frame `name`, `index`.
    pub fn use_frame(&mut self, name: &str, index: usize) {
        if self
            .frame
            .as_ref()
            .is_none_or(|(n, i)| n != name || *i != index)
        {
            *self = Self {
                frame: Some((name.to_owned(), index)),
                ..Self::default()
            };
        }
    }

    /// The region's place, computing its features (class features, colour statistics) with
    /// `compute` if its pixels are new.
    pub(crate) fn region(
        &mut self,
        r: &Region,
        compute: impl FnOnce() -> (Vec<f64>, [f64; 17]),
    ) -> CachedId {
        let p = &r.pixels;
        let key = (
            p.len(),
            p.first().copied().unwrap_or(0),
            p.get(p.len() / 2).copied().unwrap_or(0),
            p.last().copied().unwrap_or(0),
        );
        let bucket = self.by_key.entry(key).or_default();
        if let Some(&k) = bucket.iter().find(|&&k| self.regions[k].pixels == *p) {
            self.hits += 1;
            return CachedId(k);
        }
        self.misses += 1;
        let (features, colour) = compute();
        let k = self.regions.len();
        self.regions.push(CachedRegion {
            pixels: p.clone(),
            features,
            colour,
        });
        bucket.push(k);
        CachedId(k)
    }

    /// The class features and colour statistics of a cached region.
    #[must_use]
    pub(crate) fn features(&self, id: CachedId) -> (&[f64], &[f64; 17]) {
        let r = &self.regions[id.0];
        (&r.features, &r.colour)
    }

    /// F_SP(supported, supporter), computed with `compute` the first time.
    pub(crate) fn pair(
        &mut self,
        supported: CachedId,
        supporter: CachedId,
        compute: impl FnOnce() -> [f64; 20],
    ) -> [f64; 20] {
        *self
            .pairs
            .entry((supported.0, supporter.0))
            .or_insert_with(compute)
    }

    /// Regions found by their pixels, and regions computed, so far.
    #[must_use]
    pub fn region_hits_and_misses(&self) -> (usize, usize) {
        (self.hits, self.misses)
    }
}
