//! The paper's graph measures on the undirected versions of two graphs over one vertex set
//! (Section 6 and the supplement), with these definitions (NOTES 6, 7):
//! - Cheeger: |(u_G - l_G) - (u_H - l_H)| with l = (1 - lambda_2)/2 and u = sqrt(2 - 2 lambda_2),
//!   lambda_2 the second largest eigenvalue of the random walk matrix D^-1 A;
//! - Spectral: ||P_G - P_H||_F / sqrt(|V(H)|), P the orthogonal projection onto the eigenspace
//!   of the second smallest eigenvalue of the normalised Laplacian I - D^-1/2 A D^-1/2 (the
//!   whole eigenspace where the eigenvalue repeats, so the solver's choice does not matter);
//! - Naive: |M_G xor M_H| / |M_G or M_H| on the (directed) adjacency matrices.
//!
//! Conventions, so that no measure is ever NaN: an isolated vertex gets a self-loop in the
//! random walk (it stays put: P_ii = 1, its Laplacian row is 0), so each connected component,
//! isolated vertices included, adds an eigenvalue 1 to D^-1 A and 0 to the Laplacian; a graph
//! of fewer than two vertices has lambda_2 = 1 (l = u = 0) and P = 0; Naive of two empty
//! matrices is 0; lambda_2 within 1e-10 of 1 is 1 (see [`lambda2`]).

use nalgebra::{DMatrix, SymmetricEigen};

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

/// The spectral measure of a prediction `g` against the ground truth `h`.
#[must_use]
pub fn spectral(g: &DMatrix<f64>, h: &DMatrix<f64>) -> f64 {
    let n = h.nrows();
    if n == 0 {
        return 0.0;
    }
    (fiedler_projection(g) - fiedler_projection(h)).norm() / (n as f64).sqrt()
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
