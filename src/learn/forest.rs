//! A random forest (Breiman 2001, "Random Forests", Machine Learning 45) of CART trees with
//! Gini splits, for P_C. Written here rather than taken from a crate: `smartcore`'s forest
//! gives no class probabilities (its issue 50), which P_C must give, and `linfa-trees` has
//! no forest and brings `ndarray`. A forest's probabilities are averages of its leaves' class
//! shares, so it saturates: a region whose features lie beyond anything seen in training
//! falls into the outermost leaves and is not extrapolated into a confident class, as a
//! linear model's would be.

use serde::{Deserialize, Serialize};

use super::LearnError;
use crate::synth::rng::Rng;

/// The largest depth a tree may be given ([`ForestConfig::max_depth`]).
pub const MAX_DEPTH: usize = 64;

/// Settings of a forest's fit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ForestConfig {
    /// Trees in the forest.
    pub trees: usize,
    /// Depth at most of a tree (the root is depth 0).
    pub max_depth: usize,
    /// Training samples at least in a leaf.
    pub min_leaf: usize,
    /// Features tried at each split; `None`: the square root of the features (Breiman's).
    pub features_per_split: Option<usize>,
    /// Seed of the bootstrap samples and feature draws (tree k draws from its own stream).
    pub seed: u64,
}

impl Default for ForestConfig {
    fn default() -> Self {
        Self {
            trees: 100,
            max_depth: 20,
            min_leaf: 3,
            features_per_split: None,
            seed: 1,
        }
    }
}

/// One node of a tree, in preorder: a split's left child is the next node.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Node {
    /// Feature, threshold (values at or below it go left) and the right child's index.
    Split(u16, f64, u32),
    /// The leaf's training share of each label present in it: (label, share).
    Leaf(Vec<(u16, f32)>),
}

/// One tree: its nodes in preorder, the root first.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tree {
    pub nodes: Vec<Node>,
}

/// A fitted forest: P(y = k | x) is the mean over the trees of the share of label k in the
/// leaf that x falls into.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RandomForest {
    pub labels: Vec<String>,
    pub feature_names: Vec<String>,
    /// The value a missing (non-finite) feature takes: its training mean.
    pub fill: Vec<f64>,
    pub trees: Vec<Tree>,
}

impl RandomForest {
    /// Fits on rows `x` (finite) with labels `y` (indices into `labels`). Trees are fitted on
    /// the available cores; tree k's draws come from its own stream of `cfg.seed`, so the
    /// forest does not depend on the number of cores.
    pub fn fit(
        x: &[Vec<f64>],
        y: &[usize],
        labels: Vec<String>,
        feature_names: Vec<String>,
        cfg: &ForestConfig,
    ) -> Result<Self, LearnError> {
        let dims = feature_names.len();
        let k = labels.len();
        if x.is_empty() {
            return Err(LearnError::EmptyTrainingSet);
        }
        if k < 2 || k > usize::from(u16::MAX) || dims > usize::from(u16::MAX) {
            return Err(LearnError::Invalid(format!(
                "a forest needs 2 to 65535 labels and at most 65535 features, got {k} and {dims}"
            )));
        }
        if cfg.trees == 0 || cfg.min_leaf == 0 {
            return Err(LearnError::Invalid(
                "a forest needs at least one tree and one sample a leaf".into(),
            ));
        }
        // Trees grow by recursion on worker threads: a bound keeps their stacks safe.
        if cfg.max_depth > MAX_DEPTH {
            return Err(LearnError::Invalid(format!(
                "a tree's depth is at most {MAX_DEPTH}, got {}",
                cfg.max_depth
            )));
        }
        if x.len() != y.len() {
            return Err(LearnError::Invalid(format!(
                "{} training rows but {} labels",
                x.len(),
                y.len()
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
        let mtry = cfg
            .features_per_split
            .unwrap_or_else(|| (dims as f64).sqrt().round() as usize)
            .clamp(1, dims.max(1));
        // The rows in a canonical order (by label, then feature values), so that the forest
        // does not depend on the order the samples came in (regions numbered otherwise, frames
        // prepared in another order): the bootstrap draws positions.
        let mut order: Vec<usize> = (0..x.len()).collect();
        order.sort_by(|&a, &b| {
            y[a].cmp(&y[b]).then_with(|| {
                x[a].iter()
                    .zip(&x[b])
                    .map(|(u, v)| u.total_cmp(v))
                    .find(|o| o.is_ne())
                    .unwrap_or(std::cmp::Ordering::Equal)
            })
        });
        let xs: Vec<Vec<f64>> = order.iter().map(|&i| x[i].clone()).collect();
        let ys: Vec<usize> = order.iter().map(|&i| y[i]).collect();
        let n = xs.len() as f64;
        let fill = (0..dims)
            .map(|j| xs.iter().map(|r| r[j]).sum::<f64>() / n)
            .collect();
        let data = Data {
            x: &xs,
            y: &ys,
            labels: k,
        };
        let threads = std::thread::available_parallelism()
            .map_or(1, std::num::NonZeroUsize::get)
            .min(cfg.trees);
        let mut trees: Vec<Option<Tree>> = vec![None; cfg.trees];
        std::thread::scope(|s| {
            for (t, chunk) in trees.chunks_mut(cfg.trees.div_ceil(threads)).enumerate() {
                let data = &data;
                let first = t * cfg.trees.div_ceil(threads);
                s.spawn(move || {
                    for (i, slot) in chunk.iter_mut().enumerate() {
                        let mut rng = Rng::for_item(cfg.seed, (first + i) as u64);
                        *slot = Some(data.grow(&mut rng, cfg, mtry));
                    }
                });
            }
        });
        Ok(Self {
            labels,
            feature_names,
            fill,
            trees: trees.into_iter().flatten().collect(),
        })
    }

    /// P(y = k | x) for every label; a non-finite feature takes its training mean.
    #[must_use]
    pub fn predict(&self, x: &[f64]) -> Vec<f64> {
        let mut p = vec![0.0; self.labels.len()];
        if self.trees.is_empty() {
            return p;
        }
        let value = |f: usize| -> f64 {
            match x.get(f) {
                Some(v) if v.is_finite() => *v,
                _ => self.fill.get(f).copied().unwrap_or(0.0),
            }
        };
        for tree in &self.trees {
            let mut i = 0;
            // `check` makes every child come after its parent, so this ends.
            while let Some(node) = tree.nodes.get(i) {
                match node {
                    Node::Split(f, t, right) => {
                        i = if value(usize::from(*f)) <= *t {
                            i + 1
                        } else {
                            *right as usize
                        };
                    }
                    Node::Leaf(shares) => {
                        for &(l, s) in shares {
                            if let Some(v) = p.get_mut(usize::from(l)) {
                                *v += f64::from(s);
                            }
                        }
                        break;
                    }
                }
            }
        }
        let trees = self.trees.len() as f64;
        for v in &mut p {
            *v /= trees;
        }
        p
    }

    /// Checks that the forest is internally consistent (after loading a file): every split
    /// reads a feature the forest has and points forward to a node of its tree, every leaf's
    /// labels exist and its shares are finite.
    pub fn check(&self) -> Result<(), LearnError> {
        let d = self.feature_names.len();
        let k = self.labels.len();
        let bad = |what: String| Err(LearnError::Invalid(format!("forest model: {what}")));
        if self.fill.len() != d || self.fill.iter().any(|v| !v.is_finite()) {
            return bad(format!(
                "{} fill values for {d} features, or one not finite",
                self.fill.len()
            ));
        }
        if self.trees.is_empty() {
            return bad("no trees".into());
        }
        for (t, tree) in self.trees.iter().enumerate() {
            let len = tree.nodes.len();
            if len == 0 {
                return bad(format!("tree {t} has no nodes"));
            }
            for (i, node) in tree.nodes.iter().enumerate() {
                let ok = match node {
                    Node::Split(f, th, right) => {
                        usize::from(*f) < d
                            && th.is_finite()
                            && (*right as usize) > i + 1
                            && (*right as usize) < len
                    }
                    Node::Leaf(shares) => {
                        shares
                            .iter()
                            .all(|&(l, s)| usize::from(l) < k && s.is_finite() && s >= 0.0)
                            // A leaf's label shares sum to one (a leaf no training
                            // sample reached, which a tree may grow, holds none).
                            && (shares.is_empty()
                                || (shares.iter().map(|&(_, s)| f64::from(s)).sum::<f64>() - 1.0)
                                    .abs()
                                    < 1e-3)
                    }
                };
                if !ok {
                    return bad(format!(
                        "tree {t}, node {i}: a feature, label or child out of range, a value not finite, or a leaf's shares not summing to 1"
                    ));
                }
            }
        }
        Ok(())
    }

    /// Nodes in all trees.
    #[must_use]
    pub fn node_count(&self) -> usize {
        self.trees.iter().map(|t| t.nodes.len()).sum()
    }
}

/// The training set a tree grows on.
struct Data<'a> {
    x: &'a [Vec<f64>],
    y: &'a [usize],
    labels: usize,
}

/// The best split found at a node: feature, threshold, Gini gain.
struct Split {
    feature: usize,
    threshold: f64,
    score: f64,
}

impl Data<'_> {
    /// One tree on a bootstrap sample (n draws with replacement).
    fn grow(&self, rng: &mut Rng, cfg: &ForestConfig, mtry: usize) -> Tree {
        let n = self.x.len();
        let sample: Vec<usize> = (0..n)
            .map(|_| ((rng.unit() * n as f64) as usize).min(n - 1))
            .collect();
        let mut nodes = Vec::new();
        self.grow_node(sample, 0, rng, cfg, mtry, &mut nodes);
        Tree { nodes }
    }

    fn counts(&self, idx: &[usize]) -> Vec<usize> {
        let mut c = vec![0; self.labels];
        for &i in idx {
            c[self.y[i]] += 1;
        }
        c
    }

    fn grow_node(
        &self,
        idx: Vec<usize>,
        depth: usize,
        rng: &mut Rng,
        cfg: &ForestConfig,
        mtry: usize,
        nodes: &mut Vec<Node>,
    ) {
        let counts = self.counts(&idx);
        let pure = counts.iter().filter(|&&c| c > 0).count() <= 1;
        let split = if pure || depth >= cfg.max_depth || idx.len() < 2 * cfg.min_leaf {
            None
        } else {
            self.best_split(&idx, &counts, rng, cfg.min_leaf, mtry)
        };
        let Some(split) = split else {
            let total = idx.len().max(1) as f32;
            nodes.push(Node::Leaf(
                counts
                    .iter()
                    .enumerate()
                    .filter(|(_, c)| **c > 0)
                    .map(|(l, &c)| (l as u16, c as f32 / total))
                    .collect(),
            ));
            return;
        };
        let (left, right): (Vec<usize>, Vec<usize>) = idx
            .into_iter()
            .partition(|&i| self.x[i][split.feature] <= split.threshold);
        let at = nodes.len();
        nodes.push(Node::Split(split.feature as u16, split.threshold, 0));
        self.grow_node(left, depth + 1, rng, cfg, mtry, nodes);
        let right_at = nodes.len() as u32;
        nodes[at] = Node::Split(split.feature as u16, split.threshold, right_at);
        self.grow_node(right, depth + 1, rng, cfg, mtry, nodes);
    }

    /// The split of largest Gini gain over `mtry` features drawn at random (further features
    /// are tried while none of those drawn can split), each side keeping `min_leaf` samples.
    fn best_split(
        &self,
        idx: &[usize],
        counts: &[usize],
        rng: &mut Rng,
        min_leaf: usize,
        mtry: usize,
    ) -> Option<Split> {
        let dims = self.x.first().map_or(0, Vec::len);
        let mut order: Vec<usize> = (0..dims).collect();
        let total_sq: f64 = counts.iter().map(|&c| (c * c) as f64).sum();
        let n = idx.len();
        let parent = total_sq / n as f64;
        let mut best: Option<Split> = None;
        let mut values: Vec<(f64, usize)> = Vec::with_capacity(n);
        for tried in 0..dims {
            if tried >= mtry && best.is_some() {
                break;
            }
            // A partial Fisher-Yates shuffle draws the features without replacement.
            let pick =
                tried + ((rng.unit() * (dims - tried) as f64) as usize).min(dims - tried - 1);
            order.swap(tried, pick);
            let f = order[tried];
            values.clear();
            values.extend(idx.iter().map(|&i| (self.x[i][f], self.y[i])));
            values.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
            let mut left = vec![0usize; self.labels];
            let (mut sq_left, mut sq_right) = (0.0, total_sq);
            for s in 0..n - 1 {
                let l = values[s].1;
                let right_count = counts[l] - left[l];
                sq_left += (2 * left[l] + 1) as f64;
                sq_right -= (2 * right_count - 1) as f64;
                left[l] += 1;
                let (nl, nr) = (s + 1, n - s - 1);
                if nl < min_leaf || nr < min_leaf || values[s].0 == values[s + 1].0 {
                    continue;
                }
                // Gini gain up to constants: sum of squared counts over size, per side.
                let score = sq_left / nl as f64 + sq_right / nr as f64 - parent;
                if score > 1e-12 && best.as_ref().is_none_or(|b| score > b.score) {
                    best = Some(Split {
                        feature: f,
                        threshold: values[s].0 + (values[s + 1].0 - values[s].0) / 2.0,
                        score,
                    });
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(n: usize, prefix: &str) -> Vec<String> {
        (0..n).map(|i| format!("{prefix}{i}")).collect()
    }

    /// Two classes by a threshold on one feature, a third on a product of two: a forest
    /// learns both, and gives probabilities that sum to one.
    #[test]
    fn a_forest_learns_thresholds_and_interactions() {
        let mut rng = Rng::new(3);
        let mut x = Vec::new();
        let mut y = Vec::new();
        for _ in 0..600 {
            let row = vec![rng.unit(), rng.unit(), rng.unit()];
            let label = if row[0] < 0.3 {
                0
            } else if (row[1] - 0.5) * (row[2] - 0.5) > 0.0 {
                1
            } else {
                2
            };
            x.push(row);
            y.push(label);
        }
        let f = RandomForest::fit(
            &x,
            &y,
            names(3, "c"),
            names(3, "f"),
            &ForestConfig::default(),
        )
        .expect("fit");
        f.check().expect("consistent");
        let mut right = 0;
        for _ in 0..300 {
            let row = [rng.unit(), rng.unit(), rng.unit()];
            let truth = if row[0] < 0.3 {
                0
            } else if (row[1] - 0.5) * (row[2] - 0.5) > 0.0 {
                1
            } else {
                2
            };
            let p = f.predict(&row);
            assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-5, "{p:?}");
            if super::super::logistic::argmax(&p) == truth {
                right += 1;
            }
        }
        assert!(right > 270, "{right} of 300 right");
    }

    /// Far outside the training range the forest's answer is that of the outermost
    /// leaves: no more confident than there.
    #[test]
    fn a_forest_does_not_extrapolate() {
        let x: Vec<Vec<f64>> = (0..200).map(|i| vec![f64::from(i) / 200.0]).collect();
        let y: Vec<usize> = (0..200).map(|i| usize::from(i >= 100)).collect();
        let f = RandomForest::fit(
            &x,
            &y,
            names(2, "c"),
            names(1, "f"),
            &ForestConfig::default(),
        )
        .expect("fit");
        assert_eq!(f.predict(&[1e9]), f.predict(&[1.0]));
        assert_eq!(f.predict(&[-1e9]), f.predict(&[0.0]));
        // A missing value takes the training mean.
        assert_eq!(f.predict(&[f64::NAN]), f.predict(&[f.fill[0]]));
    }

    /// The order of the training rows does not change the forest.
    #[test]
    fn the_order_of_the_samples_does_not_matter() {
        let x: Vec<Vec<f64>> = (0..120)
            .map(|i| vec![f64::from(i % 11), f64::from(i % 7) * 0.5])
            .collect();
        let y: Vec<usize> = (0..120).map(|i| (i % 11 + i % 7) % 3).collect();
        let cfg = ForestConfig::default();
        let a = RandomForest::fit(&x, &y, names(3, "c"), names(2, "f"), &cfg).expect("fit");
        let (xr, yr): (Vec<Vec<f64>>, Vec<usize>) =
            x.iter().cloned().zip(y.iter().copied()).rev().unzip();
        let b = RandomForest::fit(&xr, &yr, names(3, "c"), names(2, "f"), &cfg).expect("fit");
        assert_eq!(a.trees, b.trees);
    }

    #[test]
    fn the_same_seed_gives_the_same_forest_and_json_round_trips() {
        let x: Vec<Vec<f64>> = (0..100)
            .map(|i| vec![f64::from(i % 7), f64::from(i % 5)])
            .collect();
        let y: Vec<usize> = (0..100).map(|i| (i % 7 + i % 5) % 3).collect();
        let cfg = ForestConfig::default();
        let a = RandomForest::fit(&x, &y, names(3, "c"), names(2, "f"), &cfg).expect("fit");
        let b = RandomForest::fit(&x, &y, names(3, "c"), names(2, "f"), &cfg).expect("fit");
        assert_eq!(a, b);
        let json = serde_json::to_string(&a).expect("json");
        let back: RandomForest = serde_json::from_str(&json).expect("read");
        assert_eq!(a, back);
    }

    /// Settings a forest cannot grow with are refused, not run.
    #[test]
    fn impossible_settings_are_refused() {
        let x = vec![vec![0.0], vec![1.0]];
        let y = vec![0, 1];
        for cfg in [
            ForestConfig {
                trees: 0,
                ..ForestConfig::default()
            },
            ForestConfig {
                min_leaf: 0,
                ..ForestConfig::default()
            },
            ForestConfig {
                max_depth: MAX_DEPTH + 1,
                ..ForestConfig::default()
            },
        ] {
            assert!(RandomForest::fit(&x, &y, names(2, "c"), names(1, "f"), &cfg).is_err());
        }
        assert!(
            RandomForest::fit(
                &[],
                &[],
                names(2, "c"),
                names(1, "f"),
                &ForestConfig::default()
            )
            .is_err()
        );
    }

    /// A file whose split points back (a loop) or past its tree is refused.
    #[test]
    fn check_refuses_broken_trees() {
        let f = |nodes: Vec<Node>| RandomForest {
            labels: names(2, "c"),
            feature_names: names(1, "f"),
            fill: vec![0.0],
            trees: vec![Tree { nodes }],
        };
        let leaf = || Node::Leaf(vec![(0, 1.0)]);
        assert!(
            f(vec![Node::Split(0, 0.5, 2), leaf(), leaf()])
                .check()
                .is_ok()
        );
        assert!(
            f(vec![Node::Split(0, 0.5, 0), leaf(), leaf()])
                .check()
                .is_err()
        );
        assert!(
            f(vec![Node::Split(0, 0.5, 3), leaf(), leaf()])
                .check()
                .is_err()
        );
        assert!(
            f(vec![Node::Split(1, 0.5, 2), leaf(), leaf()])
                .check()
                .is_err()
        );
        assert!(f(vec![Node::Leaf(vec![(2, 1.0)])]).check().is_err());
        assert!(f(vec![Node::Leaf(vec![(0, f32::NAN)])]).check().is_err());
        assert!(
            f(vec![Node::Leaf(vec![(0, 0.0), (1, 0.0)])])
                .check()
                .is_err()
        );
        assert!(
            f(vec![Node::Leaf(vec![(0, 0.5), (1, 0.5)])])
                .check()
                .is_ok()
        );
        assert!(f(vec![]).check().is_err());
    }
}
