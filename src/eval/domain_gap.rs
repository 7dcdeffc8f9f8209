//! How far a real dataset's features lie from those of the data the learned parts were trained
//! on (generated rooms): per feature, the standardised mean shift, the spread ratio, the
//! Kolmogorov-Smirnov distance, the share of real values outside the training range and the
//! real median in training standard deviations.

use serde::Serialize;

/// Summary of one feature's finite values.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Summary {
    pub count: usize,
    pub mean: f64,
    pub std: f64,
    pub min: f64,
    pub median: f64,
    pub max: f64,
}

impl Summary {
    /// Of `sorted`, finite values in ascending order.
    fn of_sorted(sorted: &[f64]) -> Self {
        let n = sorted.len();
        if n == 0 {
            return Self {
                count: 0,
                mean: f64::NAN,
                std: f64::NAN,
                min: f64::NAN,
                median: f64::NAN,
                max: f64::NAN,
            };
        }
        let mean = sorted.iter().sum::<f64>() / n as f64;
        let var = sorted.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
        Self {
            count: n,
            mean,
            std: var.sqrt(),
            min: sorted[0],
            median: sorted[n / 2],
            max: sorted[n - 1],
        }
    }
}

/// One feature's gap between the reference (training) and the real distribution.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FeatureGap {
    pub name: String,
    /// Which learned part reads it: "region" (P_C), "support" (D_SP), "scene" (D_SC).
    pub group: String,
    pub reference: Summary,
    pub real: Summary,
    /// (real mean - reference mean) / reference std.
    pub mean_shift: f64,
    /// real std / reference std.
    pub spread_ratio: f64,
    /// The two-sample Kolmogorov-Smirnov distance, in [0, 1].
    pub ks: f64,
    /// The share of real values below the reference minimum or above its maximum.
    pub outside: f64,
    /// (real median - reference mean) / reference std: the aim is |.| <= 1.
    pub median_offset: f64,
}

/// The two-sample Kolmogorov-Smirnov distance of two ascending samples: the largest gap
/// between their empirical distribution functions. NaN when either is empty.
#[must_use]
pub fn ks_distance(a: &[f64], b: &[f64]) -> f64 {
    if a.is_empty() || b.is_empty() {
        return f64::NAN;
    }
    let (na, nb) = (a.len() as f64, b.len() as f64);
    let (mut i, mut j, mut d) = (0usize, 0usize, 0.0_f64);
    while i < a.len() && j < b.len() {
        let v = a[i].min(b[j]);
        while i < a.len() && a[i] <= v {
            i += 1;
        }
        while j < b.len() && b[j] <= v {
            j += 1;
        }
        d = d.max((i as f64 / na - j as f64 / nb).abs());
    }
    d
}

/// The finite values, sorted.
fn sorted_finite(values: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.filter(|v| v.is_finite()).collect();
    v.sort_unstable_by(f64::total_cmp);
    v
}

/// The gap of one feature, from its reference and real values (non-finite ones left out).
#[must_use]
pub fn feature_gap(name: &str, group: &str, reference: &[f64], real: &[f64]) -> FeatureGap {
    let a = sorted_finite(reference.iter().copied());
    let b = sorted_finite(real.iter().copied());
    let (r, q) = (Summary::of_sorted(&a), Summary::of_sorted(&b));
    // A constant reference feature: shifts in units of a tiny spread would be meaningless.
    let sd = if r.std > 1e-12 { r.std } else { f64::NAN };
    let outside = if b.is_empty() || a.is_empty() {
        f64::NAN
    } else {
        b.iter().filter(|&&v| v < r.min || v > r.max).count() as f64 / b.len() as f64
    };
    FeatureGap {
        name: name.to_owned(),
        group: group.to_owned(),
        mean_shift: (q.mean - r.mean) / sd,
        spread_ratio: q.std / sd,
        ks: ks_distance(&a, &b),
        outside,
        median_offset: (q.median - r.mean) / sd,
        reference: r,
        real: q,
    }
}

/// The gaps of every column of two tables of rows (each row one sample, `names` its columns).
#[must_use]
pub fn table_gaps(
    names: &[String],
    group: &str,
    reference: &[Vec<f64>],
    real: &[Vec<f64>],
) -> Vec<FeatureGap> {
    names
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let col = |rows: &[Vec<f64>]| -> Vec<f64> {
                rows.iter().filter_map(|r| r.get(k).copied()).collect()
            };
            feature_gap(name, group, &col(reference), &col(real))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ks_of_equal_samples_is_zero_and_of_disjoint_ones_one() {
        let a = [1.0, 2.0, 3.0];
        assert_eq!(ks_distance(&a, &a), 0.0);
        assert_eq!(ks_distance(&a, &[4.0, 5.0]), 1.0);
        // Half of b lies below all of a.
        assert!((ks_distance(&[2.0, 3.0], &[0.0, 2.5]) - 0.5).abs() < 1e-12);
        assert!(ks_distance(&[], &a).is_nan());
    }

    #[test]
    fn a_shifted_feature_reports_its_shift_in_reference_deviations() {
        let reference: Vec<f64> = (0..1000).map(|i| f64::from(i % 10)).collect();
        let real: Vec<f64> = reference.iter().map(|v| v + 14.0).collect();
        let g = feature_gap("x", "region", &reference, &real);
        let sd = g.reference.std;
        assert!((g.mean_shift - 14.0 / sd).abs() < 1e-9, "{g:?}");
        assert!((g.spread_ratio - 1.0).abs() < 1e-9);
        assert_eq!(g.ks, 1.0);
        assert_eq!(g.outside, 1.0);
        // Non-finite values (regions without depth) are left out, not counted.
        let g = feature_gap("x", "region", &[1.0, 2.0, f64::NAN], &[1.5, f64::INFINITY]);
        assert_eq!((g.reference.count, g.real.count), (2, 1));
        assert_eq!(g.outside, 0.0);
    }
}
