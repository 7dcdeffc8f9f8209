//! The doubt order: per frame, a doubt from its regions' supporter confidences
//! ([`super::confidence`]) that orders frames for annotation, least confident first, and the
//! order of a frame's regions that "jump to the least-confident object" walks.

use serde::{Deserialize, Serialize};

use super::inference::FrameInference;

/// How a frame's doubt sums up its regions' confidences.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum DoubtMeasure {
    /// The lowest confidence of any region (the frame's weakest supporter).
    #[default]
    Lowest,
    /// The mean confidence of its regions.
    Mean,
    /// The expected number of wrong supporters, sum_i (1 - confidence_i): the corrections
    /// the model expects an annotator to make.
    ExpectedWrong,
}

/// A frame's doubt: what its regions' confidences say.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameDoubt {
    /// The frame's position in its dataset.
    pub index: usize,
    /// Regions with a confidence.
    pub objects: usize,
    /// The lowest and the mean confidence (`None` without any region with a confidence).
    pub lowest: Option<f64>,
    pub mean: Option<f64>,
    /// sum_i (1 - confidence_i).
    pub expected_wrong: f64,
}

impl FrameDoubt {
    /// The doubt of frame `index` from its inference.
    #[must_use]
    pub fn of(index: usize, inference: &FrameInference) -> Self {
        let c: Vec<f64> = inference
            .regions
            .iter()
            .filter_map(|r| r.confidence.map(|c| c.probability))
            .collect();
        let lowest = c.iter().copied().reduce(f64::min);
        let mean = (!c.is_empty()).then(|| c.iter().sum::<f64>() / c.len() as f64);
        Self {
            index,
            objects: c.len(),
            lowest,
            mean,
            expected_wrong: c.iter().map(|p| 1.0 - p).sum(),
        }
    }

    /// The frame's confidence under `measure` (higher: surer), `None` without any region
    /// with a confidence. For [`DoubtMeasure::ExpectedWrong`] it is minus the expected count.
    #[must_use]
    pub fn confidence(&self, measure: DoubtMeasure) -> Option<f64> {
        match measure {
            DoubtMeasure::Lowest => self.lowest,
            DoubtMeasure::Mean => self.mean,
            DoubtMeasure::ExpectedWrong => (self.objects > 0).then_some(-self.expected_wrong),
        }
    }
}

/// Frame indices in doubt order: least confident first under `measure`, ties by frame index;
/// frames without any confidence (no regions, or a method without a support problem) last,
/// by index. The same doubts give the same order whatever their order in the slice.
#[must_use]
pub fn doubt_order(doubts: &[FrameDoubt], measure: DoubtMeasure) -> Vec<usize> {
    let mut keyed: Vec<(Option<f64>, usize)> = doubts
        .iter()
        .map(|d| (d.confidence(measure), d.index))
        .collect();
    keyed.sort_by(|a, b| match (a.0, b.0) {
        (Some(x), Some(y)) => x.total_cmp(&y).then(a.1.cmp(&b.1)),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => a.1.cmp(&b.1),
    });
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// The regions of an inference in confidence order: least confident first, ties by region
/// id; regions without a confidence last (what "jump to the least-confident object" walks).
#[must_use]
pub fn region_order(inference: &FrameInference) -> Vec<usize> {
    let doubts: Vec<FrameDoubt> = inference
        .regions
        .iter()
        .map(|r| FrameDoubt {
            index: r.region,
            objects: usize::from(r.confidence.is_some()),
            lowest: r.confidence.map(|c| c.probability),
            mean: r.confidence.map(|c| c.probability),
            expected_wrong: r.confidence.map_or(0.0, |c| 1.0 - c.probability),
        })
        .collect();
    doubt_order(&doubts, DoubtMeasure::Lowest)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn doubt(index: usize, lowest: Option<f64>) -> FrameDoubt {
        FrameDoubt {
            index,
            objects: usize::from(lowest.is_some()),
            lowest,
            mean: lowest,
            expected_wrong: lowest.map_or(0.0, |l| 1.0 - l),
        }
    }

    #[test]
    fn doubt_order_is_least_confident_first_ties_by_index_whatever_the_input_order() {
        let d = vec![
            doubt(4, Some(0.9)),
            doubt(2, None),
            doubt(7, Some(0.3)),
            doubt(1, Some(0.9)),
            doubt(0, None),
            doubt(3, Some(0.3)),
        ];
        let want = vec![3, 7, 1, 4, 0, 2];
        assert_eq!(doubt_order(&d, DoubtMeasure::Lowest), want);
        let mut reversed = d.clone();
        reversed.reverse();
        assert_eq!(doubt_order(&reversed, DoubtMeasure::Lowest), want);
        assert_eq!(doubt_order(&d, DoubtMeasure::ExpectedWrong), want);
    }
}
