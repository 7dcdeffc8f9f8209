//! The paper's graph measures of a predicted scene graph G against the ground truth H
//! (Section 6 and the supplement), on the undirected versions of the graphs, with these
//! definitions (NOTES 6, 7):
//! - Cheeger: |(u_G - l_G) - (u_H - l_H)| with l = (1 - lambda_2)/2 and u = sqrt(2 - 2 lambda_2),
//!   lambda_2 the second largest eigenvalue of the random walk matrix D^-1 A, each graph's
//!   bounds computed **on its own vertices** (a difference of two numbers: nothing is padded);
//! - Spectral: ||P_G - P_H||_F / sqrt(|V(H)|), P a graph's orthogonal projection onto the
//!   eigenspace of the second smallest eigenvalue of its own normalised Laplacian
//!   I - D^-1/2 A D^-1/2 (the whole eigenspace where the eigenvalue repeats, so the solver's
//!   choice does not matter), computed on its own vertex set and extended with zeros to the
//!   union of matched and unmatched vertices; |V(H)| is the ground truth's vertex count;
//! - Naive: |M_G xor M_H| / |M_G or M_H| on the (directed) adjacency matrices over the union
//!   (a vertex without a partner has an empty row and column in the other graph).
//!
//! Degenerate cases, so that no measure is ever NaN: a graph of fewer than two vertices has
//! lambda_2 = 1 (l = u = 0: there is no cut) and P = 0 (there is no second eigenvalue); an
//! isolated vertex (only in a hand-made graph: a scene graph is connected through its root)
//! gets a self-loop in the random walk (it stays put: P_ii = 1, its Laplacian row is 0), so each
//! connected component adds an eigenvalue 1 to D^-1 A and 0 to the Laplacian; Spectral with an
//! empty ground truth divides by 1 instead of 0; Naive of two empty matrices is 0; lambda_2 within
//! 1e-10 of 1 is 1 (see [`lambda2`]).

use nalgebra::{DMatrix, SymmetricEigen};

/// How the measures are computed, for the output that prints them (NOTES 6: state it).
pub const MEASURES_DEFINITION: &str = "Cheeger on each graph's own vertices; Spectral: each graph's own normalised-Laplacian projector, extended with zeros to the matched union, / sqrt(|V(truth)|)";

/// Eigenvalues closer than this count as one (repeated) eigenvalue.
const EIGEN_TOLERANCE: f64 = 1e-9;

/// The symmetric matrix D^-1/2 A D^-1/2 (similar to D^-1 A), with self-loops at isolated
/// vertices, of an undirected 0/1 adjacency.
fn normalised(a: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.nrows();
    let mut a = a.clone();
    for i in 0..n {
        a[(i, i)] = 0.0;
        if (0..n).all(|j| a[(i, j)] == 0.0) {
            a[(i, i)] = 1.0;
        }
    }
    let d: Vec<f64> = (0..n).map(|i| a.row(i).sum()).collect();
    DMatrix::from_fn(n, n, |i, j| a[(i, j)] / (d[i] * d[j]).sqrt())
}

/// Symmetrises a directed adjacency (an edge either way joins the two vertices).
#[must_use]
pub fn undirected(m: &[Vec<u8>]) -> DMatrix<f64> {
    let n = m.len();
    DMatrix::from_fn(n, n, |i, j| {
        let x = m[i].get(j).copied().unwrap_or(0) | m[j].get(i).copied().unwrap_or(0);
        if i != j && x > 0 { 1.0 } else { 0.0 }
    })
}

/// lambda_2: the second largest eigenvalue of D^-1 A (1 for fewer than two vertices).
#[must_use]
pub fn lambda2(a: &DMatrix<f64>) -> f64 {
    if a.nrows() < 2 {
        return 1.0;
    }
    let mut ev: Vec<f64> = SymmetricEigen::new(normalised(a))
        .eigenvalues
        .iter()
        .copied()
        .collect();
    ev.sort_by(|x, y| y.total_cmp(x));
    // A disconnected graph has lambda_2 = 1 exactly; sqrt(2 - 2 lambda_2) would turn the
    // solver's rounding error of 1e-16 into 1e-8, so values this close are snapped to 1.
    if (1.0 - ev[1]).abs() < 1e-10 {
        1.0
    } else {
        ev[1]
    }
}

/// The Cheeger bounds (l, u) of a graph.
#[must_use]
pub fn cheeger_bounds(a: &DMatrix<f64>) -> (f64, f64) {
    let l2 = lambda2(a).clamp(-1.0, 1.0);
    ((1.0 - l2) / 2.0, (2.0 - 2.0 * l2).max(0.0).sqrt())
}

/// The Cheeger measure of two graphs.
#[must_use]
pub fn cheeger(g: &DMatrix<f64>, h: &DMatrix<f64>) -> f64 {
    let (lg, ug) = cheeger_bounds(g);
    let (lh, uh) = cheeger_bounds(h);
    ((ug - lg) - (uh - lh)).abs()
}

/// The projection onto the eigenspace of the second smallest eigenvalue of the normalised
/// Laplacian (the zero matrix for fewer than two vertices).
#[must_use]
pub fn fiedler_projection(a: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.nrows();
    if n < 2 {
        return DMatrix::zeros(n, n);
    }
    let lap = DMatrix::identity(n, n) - normalised(a);
    let eig = SymmetricEigen::new(lap);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&x, &y| eig.eigenvalues[x].total_cmp(&eig.eigenvalues[y]));
    let mu2 = eig.eigenvalues[order[1]];
    let mut p = DMatrix::zeros(n, n);
    for &k in &order {
        if (eig.eigenvalues[k] - mu2).abs() <= EIGEN_TOLERANCE.max(1e-7 * mu2.abs()) {
            let u = eig.eigenvectors.column(k);
            p += u * u.transpose();
        }
    }
    p
}

/// One side of a vertex matching: for each union vertex, the graph's own vertex (if any).
type Side = Vec<Option<usize>>;

/// The spectral measure of a prediction `g` against the ground truth `h` whose vertices are
/// paired by `pairs` (union vertex k is `g`'s vertex `pairs[k].0` and `h`'s `pairs[k].1`,
/// either missing where a vertex has no partner): each projector on its own graph, extended
/// with zeros to the union, normalised by sqrt(|V(H)|) (NOTES 6). Pairs naming a vertex
/// outside its graph count as missing.
#[must_use]
pub fn spectral_matched(
    g: &DMatrix<f64>,
    h: &DMatrix<f64>,
    pairs: &[(Option<usize>, Option<usize>)],
) -> f64 {
    let (pg, ph) = (fiedler_projection(g), fiedler_projection(h));
    let sg: Side = pairs
        .iter()
        .map(|x| x.0.filter(|&i| i < g.nrows()))
        .collect();
    let sh: Side = pairs
        .iter()
        .map(|x| x.1.filter(|&i| i < h.nrows()))
        .collect();
    let entry = |p: &DMatrix<f64>, s: &Side, k: usize, l: usize| match (s[k], s[l]) {
        (Some(i), Some(j)) => p[(i, j)],
        _ => 0.0,
    };
    let mut sum = 0.0;
    for k in 0..pairs.len() {
        for l in 0..pairs.len() {
            let d = entry(&pg, &sg, k, l) - entry(&ph, &sh, k, l);
            sum += d * d;
        }
    }
    // Vertices of either graph that no pair names still carry their projector's mass.
    let unnamed = |p: &DMatrix<f64>, s: &Side| {
        let named: Vec<bool> = (0..p.nrows()).map(|i| s.contains(&Some(i))).collect();
        let mut extra = 0.0;
        for i in 0..p.nrows() {
            for j in 0..p.nrows() {
                if !named[i] || !named[j] {
                    extra += p[(i, j)] * p[(i, j)];
                }
            }
        }
        extra
    };
    sum += unnamed(&pg, &sg) + unnamed(&ph, &sh);
    sum.sqrt() / (h.nrows().max(1) as f64).sqrt()
}

/// The spectral measure of two graphs on one vertex set (vertex i of `g` is vertex i of
/// `h`); see [`spectral_matched`].
#[must_use]
pub fn spectral(g: &DMatrix<f64>, h: &DMatrix<f64>) -> f64 {
    let n = g.nrows().max(h.nrows());
    let pairs: Vec<(Option<usize>, Option<usize>)> = (0..n).map(|i| (Some(i), Some(i))).collect();
    spectral_matched(g, h, &pairs)
}

/// The three measures of one prediction against its ground truth.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GraphMeasures {
    pub cheeger: f64,
    pub spectral: f64,
    pub naive: f64,
}

/// A directed adjacency over the union vertex set, from one graph's own matrix and its side
/// of the matching (vertices without a partner elsewhere keep their edges; vertices of the
/// other graph get empty rows and columns).
#[must_use]
pub fn union_matrix(own: &[Vec<u8>], side: &[Option<usize>]) -> Vec<Vec<u8>> {
    let n = side.len();
    let mut m = vec![vec![0u8; n]; n];
    for (k, a) in side.iter().enumerate() {
        for (l, b) in side.iter().enumerate() {
            if let (Some(i), Some(j)) = (a, b)
                && own.get(*i).and_then(|r| r.get(*j)).is_some_and(|&v| v > 0)
            {
                m[k][l] = 1;
            }
        }
    }
    m
}

/// Cheeger, Spectral and Naive of a prediction (own directed adjacency `g`) against the
/// ground truth (`h`), their vertices paired by `pairs` as in [`spectral_matched`]: Cheeger
/// and each projector on the graph's own vertices, Naive over the union.
#[must_use]
pub fn measure(
    g: &[Vec<u8>],
    h: &[Vec<u8>],
    pairs: &[(Option<usize>, Option<usize>)],
) -> GraphMeasures {
    let (ug, uh) = (undirected(g), undirected(h));
    let side_g: Vec<Option<usize>> = pairs.iter().map(|x| x.0).collect();
    let side_h: Vec<Option<usize>> = pairs.iter().map(|x| x.1).collect();
    GraphMeasures {
        cheeger: cheeger(&ug, &uh),
        spectral: spectral_matched(&ug, &uh, pairs),
        naive: naive(&union_matrix(g, &side_g), &union_matrix(h, &side_h)),
    }
}

/// The naive measure |M_G xor M_H| / |M_G or M_H| of two directed 0/1 matrices of one size.
#[must_use]
pub fn naive(g: &[Vec<u8>], h: &[Vec<u8>]) -> f64 {
    let (mut xor, mut or) = (0usize, 0usize);
    for (rg, rh) in g.iter().zip(h) {
        for (&a, &b) in rg.iter().zip(rh) {
            let (a, b) = (a > 0, b > 0);
            xor += usize::from(a != b);
            or += usize::from(a || b);
        }
    }
    if or == 0 { 0.0 } else { xor as f64 / or as f64 }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn graph(n: usize, edges: &[(usize, usize)]) -> DMatrix<f64> {
        let mut a = DMatrix::zeros(n, n);
        for &(i, j) in edges {
            a[(i, j)] = 1.0;
            a[(j, i)] = 1.0;
        }
        a
    }

    #[test]
    fn lambda2_closed_forms() {
        for n in 3..9 {
            // Complete graph: -1/(n-1).
            let edges: Vec<(usize, usize)> = (0..n)
                .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
                .collect();
            assert!(
                (lambda2(&graph(n, &edges)) + 1.0 / (n as f64 - 1.0)).abs() < 1e-9,
                "K{n}"
            );
            // Cycle: cos(2 pi / n).
            let edges: Vec<(usize, usize)> = (0..n).map(|i| (i, (i + 1) % n)).collect();
            let want = (2.0 * std::f64::consts::PI / n as f64).cos();
            assert!((lambda2(&graph(n, &edges)) - want).abs() < 1e-9, "C{n}");
            // Path: cos(pi / (n-1)).
            let edges: Vec<(usize, usize)> = (0..n - 1).map(|i| (i, i + 1)).collect();
            let want = (std::f64::consts::PI / (n as f64 - 1.0)).cos();
            assert!((lambda2(&graph(n, &edges)) - want).abs() < 1e-9, "P{n}");
            // Star: the random walk's eigenvalues are 1, 0 (n - 2 times), -1.
            let edges: Vec<(usize, usize)> = (1..n).map(|i| (0, i)).collect();
            assert!(lambda2(&graph(n, &edges)).abs() < 1e-9, "S{n}");
        }
    }

    #[test]
    fn identical_graphs_measure_zero_and_nothing_is_nan() {
        let a = graph(5, &[(0, 1), (1, 2), (2, 3), (3, 4), (1, 3)]);
        assert!(cheeger(&a, &a).abs() < 1e-12);
        assert!(spectral(&a, &a).abs() < 1e-9);
        let empty = DMatrix::zeros(0, 0);
        let one = DMatrix::zeros(1, 1);
        let isolated = DMatrix::zeros(4, 4);
        for (g, h) in [
            (&empty, &empty),
            (&one, &one),
            (&isolated, &a),
            (&a, &isolated),
            (&one, &one),
        ] {
            if g.nrows() == h.nrows() {
                assert!(cheeger(g, h).is_finite() && spectral(g, h).is_finite());
            }
        }
        assert_eq!(naive(&[], &[]), 0.0);
    }

    #[test]
    fn repeated_eigenvalues_use_the_whole_eigenspace() {
        // Two disjoint triangles: the Laplacian's 0 has multiplicity 2; mu_2 = 0 too, and
        // the projection covers both component vectors.
        let a = graph(6, &[(0, 1), (1, 2), (0, 2), (3, 4), (4, 5), (3, 5)]);
        let p = fiedler_projection(&a);
        assert!((p.trace() - 2.0).abs() < 1e-9, "{}", p.trace());
        // Relabelling the vertices changes nothing.
        let b = graph(6, &[(3, 4), (4, 5), (3, 5), (0, 1), (1, 2), (0, 2)]);
        assert!(spectral(&a, &b) < 1e-9);
    }
}
