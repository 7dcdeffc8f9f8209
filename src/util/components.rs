//! 4-connected components of a label image, found on runs: each row is cut into runs of one
//! value, a run joins the runs of the row above that share its value and a column, and a
//! union-find keeps each component's first run (in scan order) as its root. So components come
//! out in the order in which a scan-order flood fill would meet them, at the cost of a few
//! operations a run rather than a stack push a pixel.

/// A row's stretch of one value: columns `start..end` of row `row`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Run {
    pub row: usize,
    pub start: usize,
    pub end: usize,
}

impl Run {
    #[must_use]
    pub fn len(&self) -> usize {
        self.end - self.start
    }

    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.end == self.start
    }
}

/// The runs of an image, in scan order, with the component of each.
pub struct Components {
    runs: Vec<Run>,
    /// The index of each run's component root (its component's first run).
    roots: Vec<usize>,
    /// Pixels of each component, at its root's index (0 elsewhere).
    sizes: Vec<usize>,
}

impl Components {
    /// The components of the `w x h` row-major `values` (which must hold `w * h` of them;
    /// fewer give no runs past their end), leaving out pixels whose value is `background`.
    pub fn of<T: Copy + PartialEq>(
        values: &[T],
        w: usize,
        h: usize,
        background: Option<T>,
    ) -> Self {
        let mut runs = Vec::new();
        let mut values_of = Vec::new();
        let mut row_starts = Vec::with_capacity(h + 1);
        for (y, row) in values.chunks_exact(w.max(1)).take(h).enumerate() {
            row_starts.push(runs.len());
            let mut x = 0;
            while let Some(&v) = row.get(x) {
                let start = x;
                x += row[x..].iter().take_while(|&&u| u == v).count();
                if background != Some(v) {
                    runs.push(Run {
                        row: y,
                        start,
                        end: x,
                    });
                    values_of.push(v);
                }
            }
        }
        row_starts.push(runs.len());
        let mut parent: Vec<usize> = (0..runs.len()).collect();
        for rows in row_starts.windows(3) {
            let (above, here) = (rows[0]..rows[1], rows[1]..rows[2]);
            let mut a = above.start;
            for r in here {
                let run = runs[r];
                // Runs above that end before this one starts touch neither it nor any later
                // run of its row.
                while a < above.end && runs[a].end <= run.start {
                    a += 1;
                }
                let mut b = a;
                while b < above.end && runs[b].start < run.end {
                    if values_of[b] == values_of[r] {
                        union(&mut parent, b, r);
                    }
                    b += 1;
                }
            }
        }
        let mut sizes = vec![0_usize; runs.len()];
        let mut roots = Vec::with_capacity(runs.len());
        for (r, run) in runs.iter().enumerate() {
            let root = find(&mut parent, r);
            sizes[root] += run.len();
            roots.push(root);
        }
        Self { runs, roots, sizes }
    }

    /// Every run, in scan order.
    #[must_use]
    pub fn runs(&self) -> &[Run] {
        &self.runs
    }

    /// The root (first run) of run `r`'s component; a root is its own.
    #[must_use]
    pub fn root(&self, r: usize) -> usize {
        self.roots[r]
    }

    /// The pixels of the component whose root is `root`.
    #[must_use]
    pub fn size(&self, root: usize) -> usize {
        self.sizes[root]
    }
}

/// The root of `r`'s set, halving the path on the way.
fn find(parent: &mut [usize], mut r: usize) -> usize {
    while parent[r] != r {
        parent[r] = parent[parent[r]];
        r = parent[r];
    }
    r
}

/// Joins the sets of `a` and `b` under the smaller root (the earlier run in scan order).
fn union(parent: &mut [usize], a: usize, b: usize) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra < rb {
        parent[rb] = ra;
    } else if rb < ra {
        parent[ra] = rb;
    }
}
