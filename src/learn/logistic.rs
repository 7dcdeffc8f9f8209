//! Multinomial logistic regression, L2-regularised, with feature standardisation, fitted by
//! L-BFGS. Written here rather than taken from `linfa-logistic`: that crate pulls in `ndarray`
//! and `argmin` (a second linear-algebra stack beside `nalgebra`) for about 150 lines of
//! optimiser, and it has no per-sample weights, which the support classifier needs ("none"
//! pairs outnumber the rest).

use serde::{Deserialize, Serialize};

use super::LearnError;

/// Mean, standard deviation and range of each feature over the training set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Standardizer {
    pub mean: Vec<f64>,
    pub std: Vec<f64>,
    /// The smallest and largest value of each feature in training: a value outside is
    /// clipped to them, so that a model never extrapolates its linear terms past what it
    /// saw (real frames lie far outside generated rooms on some features). Empty in models
    /// written before the range was kept: no clipping.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub min: Vec<f64>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub max: Vec<f64>,
}

impl Standardizer {
    /// Fits on the rows of `x`; a constant feature gets a standard deviation of 1.
    #[must_use]
    pub fn fit(x: &[Vec<f64>], dims: usize) -> Self {
        let n = x.len().max(1) as f64;
        let mut mean = vec![0.0; dims];
        for row in x {
            for (m, v) in mean.iter_mut().zip(row) {
                *m += v / n;
            }
        }
        let mut var = vec![0.0; dims];
        for row in x {
            for ((s, v), m) in var.iter_mut().zip(row).zip(&mean) {
                *s += (v - m) * (v - m) / n;
            }
        }
        let std = var
            .into_iter()
            .map(|v| if v > 1e-18 { v.sqrt() } else { 1.0 })
            .collect();
        let mut min = vec![f64::INFINITY; dims];
        let mut max = vec![f64::NEG_INFINITY; dims];
        for row in x {
            for ((lo, hi), &v) in min.iter_mut().zip(max.iter_mut()).zip(row) {
                if v.is_finite() {
                    *lo = lo.min(v);
                    *hi = hi.max(v);
                }
            }
        }
        // A feature never seen finite is left unclipped (the largest finite values: JSON has
        // no infinity).
        for (lo, hi) in min.iter_mut().zip(max.iter_mut()) {
            if lo > hi {
                *lo = f64::MIN;
                *hi = f64::MAX;
            }
        }
        Self {
            mean,
            std,
            min,
            max,
        }
    }

    /// The standardised row with a leading 1 for the bias. A missing (non-finite) value is
    /// replaced by the training mean (0 after standardisation); the count of replaced values
    /// is returned with the row.
    #[must_use]
    pub fn apply(&self, row: &[f64]) -> (Vec<f64>, usize) {
        let mut out = Vec::with_capacity(row.len() + 1);
        out.push(1.0);
        let mut replaced = 0;
        let clipped = self.min.len() == row.len() && self.max.len() == row.len();
        for (i, ((v, m), s)) in row.iter().zip(&self.mean).zip(&self.std).enumerate() {
            if v.is_finite() {
                let v = if clipped {
                    v.clamp(self.min[i], self.max[i])
                } else {
                    *v
                };
                out.push((v - m) / s);
            } else {
                replaced += 1;
                out.push(0.0);
            }
        }
        (out, replaced)
    }
}

/// Replaces non-finite values (regions without depth have no heights) by the mean of the
/// finite values of their column, the same fallback [`Standardizer::apply`] uses at
/// prediction. Returns how many values were replaced.
pub fn impute_missing(x: &mut [Vec<f64>]) -> usize {
    let dims = x.first().map_or(0, Vec::len);
    let mut sums = vec![(0.0, 0usize); dims];
    for row in x.iter() {
        for (s, v) in sums.iter_mut().zip(row) {
            if v.is_finite() {
                s.0 += v;
                s.1 += 1;
            }
        }
    }
    let mut replaced = 0;
    for row in x.iter_mut() {
        for (v, s) in row.iter_mut().zip(&sums) {
            if !v.is_finite() {
                *v = if s.1 > 0 { s.0 / s.1 as f64 } else { 0.0 };
                replaced += 1;
            }
        }
    }
    replaced
}

/// Settings of a fit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitConfig {
    /// L2 penalty on the weights (not the biases), per sample.
    pub l2: f64,
    /// L-BFGS iterations at most.
    pub max_iterations: usize,
    /// Stop when the largest gradient component is below this.
    pub tolerance: f64,
    /// Weight each sample by the inverse frequency of its label, so that every label weighs
    /// the same in total.
    pub balanced: bool,
}

impl Default for FitConfig {
    fn default() -> Self {
        Self {
            l2: 1e-3,
            max_iterations: 300,
            tolerance: 1e-6,
            balanced: true,
        }
    }
}

/// A fitted multinomial logistic regression: P(y = k | x) = softmax_k(W_k . [1, z(x)]), z the
/// standardised features.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LogisticModel {
    pub labels: Vec<String>,
    pub feature_names: Vec<String>,
    pub standardizer: Standardizer,
    /// One row per label: the bias, then one weight per feature.
    pub weights: Vec<Vec<f64>>,
    /// Iterations the fit took and its final objective.
    pub iterations: usize,
    pub objective: f64,
}

impl LogisticModel {
    /// Fits on rows `x` with labels `y` (indices into `labels`).
    pub fn fit(
        x: &[Vec<f64>],
        y: &[usize],
        labels: Vec<String>,
        feature_names: Vec<String>,
        cfg: &FitConfig,
    ) -> Result<Self, LearnError> {
        let dims = feature_names.len();
        let k = labels.len();
        if x.is_empty() {
            return Err(LearnError::EmptyTrainingSet);
        }
        if k < 2 {
            return Err(LearnError::Invalid(format!(
                "a classifier needs at least two labels, got {k}"
            )));
        }
        for (r, row) in x.iter().enumerate() {
            if row.len() != dims {
                return Err(LearnError::Invalid(format!(
                    "training row {r} has {} features, expected {dims}",
                    row.len()
                )));
            }
            if let Some(f) = row.iter().position(|v| !v.is_finite()) {
                return Err(LearnError::NonFinite {
                    row: r,
                    feature: feature_names[f].clone(),
                });
            }
        }
        if let Some(bad) = y.iter().find(|&&l| l >= k) {
            return Err(LearnError::Invalid(format!(
                "label {bad} out of range 0..{k}"
            )));
        }
        let standardizer = Standardizer::fit(x, dims);
        let z: Vec<Vec<f64>> = x.iter().map(|r| standardizer.apply(r).0).collect();
        let mut counts = vec![0usize; k];
        for &l in y {
            counts[l] += 1;
        }
        let present = counts.iter().filter(|&&c| c > 0).count().max(1);
        let sample_weight: Vec<f64> = y
            .iter()
            .map(|&l| {
                if cfg.balanced {
                    x.len() as f64 / (present as f64 * counts[l] as f64)
                } else {
                    1.0
                }
            })
            .collect();
        let total: f64 = sample_weight.iter().sum();
        let d1 = dims + 1;
        let objective = |w: &[f64], grad: &mut [f64]| -> f64 {
            for g in grad.iter_mut() {
                *g = 0.0;
            }
            let mut f = 0.0;
            let mut logits = vec![0.0; k];
            for ((row, &label), &sw) in z.iter().zip(y).zip(&sample_weight) {
                for (c, l) in logits.iter_mut().enumerate() {
                    *l = dot(&w[c * d1..(c + 1) * d1], row);
                }
                let p = softmax(&logits);
                f -= sw * p[label].max(1e-300).ln();
                for c in 0..k {
                    let e = sw * (p[c] - if c == label { 1.0 } else { 0.0 });
                    for (g, v) in grad[c * d1..(c + 1) * d1].iter_mut().zip(row) {
                        *g += e * v;
                    }
                }
            }
            f /= total;
            for g in grad.iter_mut() {
                *g /= total;
            }
            for c in 0..k {
                for j in 1..d1 {
                    let wj = w[c * d1 + j];
                    f += 0.5 * cfg.l2 * wj * wj;
                    grad[c * d1 + j] += cfg.l2 * wj;
                }
            }
            f
        };
        let (w, iterations, value) = lbfgs(
            vec![0.0; k * d1],
            objective,
            cfg.max_iterations,
            cfg.tolerance,
        );
        Ok(Self {
            labels,
            feature_names,
            standardizer,
            weights: w.chunks(d1).map(<[f64]>::to_vec).collect(),
            iterations,
            objective: value,
        })
    }

    /// P(y = k | x) for every label; non-finite features fall back to the training mean.
    #[must_use]
    pub fn predict(&self, x: &[f64]) -> Vec<f64> {
        let (z, _) = self.standardizer.apply(x);
        let logits: Vec<f64> = self.weights.iter().map(|w| dot(w, &z)).collect();
        softmax(&logits)
    }

    /// The most probable label index.
    #[must_use]
    pub fn predict_label(&self, x: &[f64]) -> usize {
        argmax(&self.predict(x))
    }

    /// Accuracy and confusion on labelled rows.
    #[must_use]
    pub fn evaluate(&self, x: &[Vec<f64>], y: &[usize]) -> super::Evaluation {
        super::Evaluation::new(
            self.labels.clone(),
            x.iter().zip(y).map(|(r, &l)| (l, self.predict_label(r))),
        )
    }

    /// Checks that the model is internally consistent (after loading a file).
    pub fn check(&self) -> Result<(), LearnError> {
        let d = self.feature_names.len();
        let ok = self.standardizer.mean.len() == d
            && self.standardizer.std.len() == d
            && self.weights.len() == self.labels.len()
            && self.weights.iter().all(|w| w.len() == d + 1)
            && self.standardizer.min.len() == self.standardizer.max.len()
            && (self.standardizer.min.is_empty() || self.standardizer.min.len() == d)
            && self
                .standardizer
                .min
                .iter()
                .zip(&self.standardizer.max)
                .all(|(lo, hi)| lo <= hi)
            && self
                .weights
                .iter()
                .flatten()
                .chain(&self.standardizer.mean)
                .chain(&self.standardizer.std)
                .all(|v| v.is_finite());
        if ok {
            Ok(())
        } else {
            Err(LearnError::Invalid(format!(
                "logistic model: {} labels, {} features, but weights or standardiser of other sizes or not finite",
                self.labels.len(),
                d
            )))
        }
    }
}

/// Index of the largest value (the first on ties).
#[must_use]
pub fn argmax(v: &[f64]) -> usize {
    let mut best = 0;
    for (i, x) in v.iter().enumerate() {
        if *x > v[best] {
            best = i;
        }
    }
    best
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn softmax(logits: &[f64]) -> Vec<f64> {
    let m = logits.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let e: Vec<f64> = logits.iter().map(|l| (l - m).exp()).collect();
    let s: f64 = e.iter().sum();
    e.into_iter().map(|v| v / s).collect()
}

/// Minimises a smooth function by L-BFGS (memory 10) with a backtracking Armijo line search.
/// `f(x, grad)` returns the value and writes the gradient. Returns the minimiser, the
/// iterations taken and the final value.
pub fn lbfgs<F>(
    mut x: Vec<f64>,
    mut f: F,
    max_iterations: usize,
    tolerance: f64,
) -> (Vec<f64>, usize, f64)
where
    F: FnMut(&[f64], &mut [f64]) -> f64,
{
    const MEMORY: usize = 10;
    let n = x.len();
    let mut g = vec![0.0; n];
    let mut value = f(&x, &mut g);
    let mut s_hist: Vec<Vec<f64>> = Vec::new();
    let mut y_hist: Vec<Vec<f64>> = Vec::new();
    let mut iterations = 0;
    let mut g_new = vec![0.0; n];
    while iterations < max_iterations {
        if g.iter().fold(0.0_f64, |m, v| m.max(v.abs())) < tolerance {
            break;
        }
        iterations += 1;
        // Two-loop recursion for the search direction -H g.
        let mut q = g.clone();
        let mut alphas = Vec::with_capacity(s_hist.len());
        for (s, yv) in s_hist.iter().zip(&y_hist).rev() {
            let rho = 1.0 / dot(yv, s);
            let a = rho * dot(s, &q);
            q.iter_mut().zip(yv).for_each(|(qi, yi)| *qi -= a * yi);
            alphas.push((a, rho));
        }
        let gamma = match (s_hist.last(), y_hist.last()) {
            (Some(s), Some(yv)) => dot(s, yv) / dot(yv, yv),
            _ => 1.0 / g.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-12),
        };
        for v in &mut q {
            *v *= gamma;
        }
        for ((s, yv), (a, rho)) in s_hist.iter().zip(&y_hist).zip(alphas.into_iter().rev()) {
            let b = rho * dot(yv, &q);
            q.iter_mut().zip(s).for_each(|(qi, si)| *qi += (a - b) * si);
        }
        let mut direction: Vec<f64> = q.into_iter().map(|v| -v).collect();
        let mut slope = dot(&direction, &g);
        if slope >= 0.0 {
            // Not a descent direction: restart from steepest descent.
            s_hist.clear();
            y_hist.clear();
            direction = g.iter().map(|v| -v).collect();
            slope = dot(&direction, &g);
        }
        let mut step = 1.0;
        let mut accepted = None;
        for _ in 0..40 {
            let trial: Vec<f64> = x
                .iter()
                .zip(&direction)
                .map(|(a, d)| a + step * d)
                .collect();
            let v = f(&trial, &mut g_new);
            if v.is_finite() && v <= value + 1e-4 * step * slope {
                accepted = Some((trial, v));
                break;
            }
            step *= 0.5;
        }
        let Some((trial, v)) = accepted else {
            break;
        };
        let s: Vec<f64> = trial.iter().zip(&x).map(|(a, b)| a - b).collect();
        let yv: Vec<f64> = g_new.iter().zip(&g).map(|(a, b)| a - b).collect();
        let converged = (value - v).abs() <= 1e-12 * value.abs().max(1.0);
        x = trial;
        g.copy_from_slice(&g_new);
        value = v;
        if dot(&s, &yv) > 1e-12 {
            s_hist.push(s);
            y_hist.push(yv);
            if s_hist.len() > MEMORY {
                s_hist.remove(0);
                y_hist.remove(0);
            }
        }
        if converged {
            break;
        }
    }
    (x, iterations, value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lbfgs_minimises_a_quadratic() {
        // f = sum_i (i+1) (x_i - i)^2.
        let (x, _, v) = lbfgs(
            vec![0.0; 5],
            |x, g| {
                let mut f = 0.0;
                for (i, (xi, gi)) in x.iter().zip(g.iter_mut()).enumerate() {
                    let c = (i + 1) as f64;
                    f += c * (xi - i as f64).powi(2);
                    *gi = 2.0 * c * (xi - i as f64);
                }
                f
            },
            100,
            1e-10,
        );
        for (i, xi) in x.iter().enumerate() {
            assert!((xi - i as f64).abs() < 1e-6, "{x:?}");
        }
        assert!(v < 1e-10);
    }

    #[test]
    fn separates_three_gaussian_blobs() {
        let mut rng = crate::synth::rng::Rng::new(7);
        let centres = [[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]];
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for n in 0..600 {
            let c = n % 3;
            x.push(vec![
                centres[c][0] + rng.normal() * 0.7,
                100.0 * (centres[c][1] + rng.normal() * 0.7),
            ]);
            y.push(c);
        }
        let labels = vec!["a".into(), "b".into(), "c".into()];
        let names = vec!["u".into(), "v".into()];
        let m = LogisticModel::fit(&x, &y, labels, names, &FitConfig::default()).unwrap();
        let correct = x
            .iter()
            .zip(&y)
            .filter(|(r, l)| m.predict_label(r) == **l)
            .count();
        assert!(correct as f64 / 600.0 > 0.97, "{correct}");
        let p = m.predict(&[4.0, 0.0]);
        assert!(p[1] > 0.9 && (p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // A missing feature falls back to its mean, not NaN.
        assert!(m.predict(&[f64::NAN, 0.0]).iter().all(|v| v.is_finite()));
    }

    #[test]
    fn refuses_empty_and_nan() {
        let labels = vec!["a".into(), "b".into()];
        let names = vec!["u".into()];
        assert!(matches!(
            LogisticModel::fit(
                &[],
                &[],
                labels.clone(),
                names.clone(),
                &FitConfig::default()
            ),
            Err(LearnError::EmptyTrainingSet)
        ));
        let e = LogisticModel::fit(
            &[vec![1.0], vec![f64::NAN]],
            &[0, 1],
            labels,
            names,
            &FitConfig::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("row 1"), "{e}");
    }
}
