//! How well a classifier's probabilities match how often it is right (a reliability
//! diagram): held-out samples binned by the probability of the class chosen, each bin's mean
//! probability against its accuracy; the expected calibration error (Guo et al. 2017, "On
//! Calibration of Modern Neural Networks", Eq. 3) and the mean log-loss of the truth.

use serde::{Deserialize, Serialize};

/// Bins of the reliability diagram, of equal width over [0, 1].
pub const RELIABILITY_BINS: usize = 10;

/// One bin of a reliability diagram.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReliabilityBin {
    /// The bin's range of the chosen class's probability.
    pub lo: f64,
    pub hi: f64,
    pub count: usize,
    /// Mean probability of the chosen class, and the share of samples where it is the truth.
    pub confidence: f64,
    pub accuracy: f64,
}

/// A reliability diagram with its summary figures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Reliability {
    pub bins: Vec<ReliabilityBin>,
    /// Expected calibration error: the bins' |accuracy - confidence|, weighted by count.
    pub ece: f64,
    /// Mean of -ln P(truth).
    pub log_loss: f64,
}

impl Reliability {
    /// From each sample's probabilities over the labels and its true label.
    #[must_use]
    pub fn new<'a>(samples: impl IntoIterator<Item = (&'a [f64], usize)>) -> Self {
        let mut sums = vec![(0usize, 0.0, 0usize); RELIABILITY_BINS];
        let mut loss = 0.0;
        let mut n = 0usize;
        for (p, truth) in samples {
            let chosen = super::logistic::argmax(p);
            let confidence = p.get(chosen).copied().unwrap_or(0.0).clamp(0.0, 1.0);
            let bin = ((confidence * RELIABILITY_BINS as f64) as usize).min(RELIABILITY_BINS - 1);
            sums[bin].0 += 1;
            sums[bin].1 += confidence;
            sums[bin].2 += usize::from(chosen == truth);
            loss -= p.get(truth).copied().unwrap_or(0.0).max(1e-12).ln();
            n += 1;
        }
        let width = 1.0 / RELIABILITY_BINS as f64;
        let bins: Vec<ReliabilityBin> = sums
            .iter()
            .enumerate()
            .map(|(i, &(count, conf, right))| {
                let c = count.max(1) as f64;
                ReliabilityBin {
                    lo: i as f64 * width,
                    hi: (i + 1) as f64 * width,
                    count,
                    confidence: conf / c,
                    accuracy: right as f64 / c,
                }
            })
            .collect();
        let total = n.max(1) as f64;
        let ece = bins
            .iter()
            .map(|b| b.count as f64 / total * (b.accuracy - b.confidence).abs())
            .sum();
        Self {
            bins,
            ece,
            log_loss: loss / total,
        }
    }

    /// The diagram as text, one line per bin with samples.
    #[must_use]
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let mut s = format!(
            "  reliability: ECE {:.3}, log-loss {:.3}\n  {:>11} {:>7} {:>10} {:>9}\n",
            self.ece, self.log_loss, "probability", "samples", "mean prob.", "accuracy"
        );
        for b in self.bins.iter().filter(|b| b.count > 0) {
            let _ = writeln!(
                s,
                "  {:>4.1}-{:<6.1} {:>7} {:>10.3} {:>9.3}",
                b.lo, b.hi, b.count, b.confidence, b.accuracy
            );
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_calibrated_classifier_has_no_calibration_error() {
        // Ten samples at 0.8 for label 0, eight of them right.
        let p = [0.8, 0.2];
        let samples: Vec<(&[f64], usize)> =
            (0..10).map(|i| (&p[..], usize::from(i >= 8))).collect();
        let r = Reliability::new(samples);
        assert!(r.ece < 1e-12, "{r:?}");
        assert_eq!(r.bins[8].count, 10);
        assert!((r.bins[8].accuracy - 0.8).abs() < 1e-12);
        let expected = -(8.0 * 0.8_f64.ln() + 2.0 * 0.2_f64.ln()) / 10.0;
        assert!((r.log_loss - expected).abs() < 1e-12);
    }

    #[test]
    fn an_overconfident_classifier_has_a_calibration_error() {
        let p = [1.0, 0.0];
        let samples: Vec<(&[f64], usize)> =
            (0..10).map(|i| (&p[..], usize::from(i >= 5))).collect();
        let r = Reliability::new(samples);
        assert!((r.ece - 0.5).abs() < 1e-12, "{r:?}");
        assert!(r.log_loss > 10.0);
    }
}
