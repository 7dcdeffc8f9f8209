//! The integer program of the support problem in the paper's over-complete form, its LP
//! relaxation (solved in a presolved reduced form by microlp's bounded-variable simplex, with
//! clarabel's interior point where the simplex fails and for the full form), rounding, and
//! branch and bound for the exact optimum.
//!
//! Variables: B_SP(i, o) for every support option o of region i (supporter and type, hidden,
//! or "is the floor"), B_C(i, c) for every candidate class, and chi(i, o, c_i, c_j) linking a
//! support choice to both regions' classes. Constraints (the paper's Section 4):
//! - sum_o B_SP(i, o) = 1 and sum_c B_C(i, c) = 1 (one supporter and one class each);
//! - B_SP(i, floor) = B_C(i, floor class) (the floor, and only the floor, needs no support);
//! - sum_{c_i, c_j} chi(i, o, c_i, c_j) = B_SP(i, o);
//! - the supported region's class, summed over all its supporters (NOTES 4, the tight form):
//!   sum_{o, c_j} chi(i, o, c_i, c_j) = B_C(i, c_i), with B_SP(i, floor) standing for the floor
//!   option's (class-free) chi under the floor class: one supporter per region, so the class
//!   chosen for i is the class every one of its chi carries;
//! - the supporter's class, summed over both support types by region j (at most one of them
//!   holds): sum_{o by j, c_i} chi(i, o, c_i, c_j) <= B_C(j, c_j);
//! - all variables in [0, 1] (the relaxation; the upper bounds follow from the equalities).
//!
//! A per-option form (sum_{c_j} chi(i, o, c_i, c_j) <= B_C(i, c_i) for each o) has the same
//! integer points but a weaker relaxation: it lets a region spread B_C over a cheap class while
//! its chi use another class's pair costs under several options.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, ZeroConeT,
};
use serde::{Deserialize, Serialize};

use super::problem::{Assignment, OptionSupporter, SupportProblem};

/// Index of a variable.
type Var = usize;

/// The LP of a problem: variable layout and constraint rows.
pub struct Lp {
    /// `b_sp[i][o]`, `b_c[i][c]`.
    b_sp: Vec<Vec<Var>>,
    b_c: Vec<Vec<Var>>,
    cost: Vec<f64>,
    /// Equality rows (coefficients, right-hand side) and inequality rows (a x <= b).
    eq: Vec<(Vec<(Var, f64)>, f64)>,
    ineq: Vec<(Vec<(Var, f64)>, f64)>,
    /// The columns of the reduced form ([`Lp::solve`]), ordered by [`Link::key`].
    links: Vec<Link>,
    /// Per region: the index of its floor option and of its floor class, where it has them.
    floor: Vec<(Option<usize>, Option<usize>)>,
    /// False where a region has more than one floor option: [`Lp::solve`] then solves the
    /// full form.
    reducible: bool,
}

/// One column of the reduced LP before merging: option `o` of region `i` under class `ci`
/// of `i` and, for a region supporter, class `cj` of supporter `j`. Its variable is the
/// option's chi (`None` for the floor option, whose B_SP is its own column, NOTES 4).
#[derive(Clone, Copy, Debug)]
struct Link {
    i: usize,
    o: usize,
    /// 0 for the floor option, 1 for a hidden supporter, 2 + j for region j.
    group: usize,
    ci: usize,
    supporter: Option<(usize, usize)>,
    chi: Option<Var>,
    /// Option cost plus pair cost.
    cost: f64,
}

impl Link {
    /// Links with one key have the same column in the reduced LP (the two support types of
    /// one supporter, or of the hidden supporter).
    fn key(&self) -> (usize, usize, usize, usize) {
        (
            self.i,
            self.group,
            self.ci,
            self.supporter.map_or(0, |s| s.1),
        )
    }
}

/// What a variable of the full LP stands for.
#[derive(Clone, Copy, Debug, PartialEq)]
enum VarKind {
    Option(usize, usize),
    Class(usize, usize),
    Chi,
}

/// Statistics of one LP solve.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LpStats {
    pub variables: usize,
    pub constraints: usize,
    pub iterations: u32,
    pub solve_ms: f64,
}

/// A solved LP.
pub struct LpSolution {
    pub x: Vec<f64>,
    pub value: f64,
    pub stats: LpStats,
}

/// Why an LP gave no solution.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LpError {
    #[error("the LP is infeasible")]
    Infeasible,
    #[error("the LP solver stopped: {0}")]
    Solver(String),
}

/// A variable fixed to 0 or 1 (branching, rounding, user edits held fixed).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fix {
    pub var: Var,
    pub value: f64,
}

const INTEGRAL: f64 = 1e-6;

impl Lp {
    /// Builds the LP of a problem.
    #[must_use]
    pub fn new(p: &SupportProblem) -> Self {
        let mut cost = Vec::new();
        let var = |c: f64, cost: &mut Vec<f64>| {
            cost.push(c);
            cost.len() - 1
        };
        let b_c: Vec<Vec<Var>> = p
            .regions
            .iter()
            .map(|r| r.classes.iter().map(|(_, c)| var(*c, &mut cost)).collect())
            .collect();
        let mut b_sp = Vec::with_capacity(p.regions.len());
        let mut eq = Vec::new();
        let mut ineq = Vec::new();
        let mut links = Vec::new();
        let mut floor = Vec::with_capacity(p.regions.len());
        let mut reducible = true;
        for (i, r) in p.regions.iter().enumerate() {
            let floor_class = (0..r.classes.len()).find(|&c| p.is_floor_class(i, c));
            let floor_option = r
                .options
                .iter()
                .position(|o| matches!(o.supporter, OptionSupporter::Floor));
            floor.push((floor_option, floor_class));
            reducible &= r
                .options
                .iter()
                .filter(|o| matches!(o.supporter, OptionSupporter::Floor))
                .count()
                <= 1;
            let mut opts = Vec::with_capacity(r.options.len());
            // The supported side, per class of i, over every option (NOTES 4).
            let mut by_ci: Vec<Vec<(Var, f64)>> = vec![Vec::new(); r.classes.len()];
            // The supporter side, per (supporter region, its class), over both types.
            let mut by_cj: std::collections::BTreeMap<(usize, usize), Vec<(Var, f64)>> =
                std::collections::BTreeMap::new();
            for (oi, o) in r.options.iter().enumerate() {
                let v = var(o.cost, &mut cost);
                opts.push(v);
                let mut link = |ci: usize, supporter: Option<(usize, usize)>, chi, pc: f64| {
                    let group = match o.supporter {
                        OptionSupporter::Floor => 0,
                        OptionSupporter::Hidden { .. } => 1,
                        OptionSupporter::Region { region, .. } => 2 + region,
                    };
                    links.push(Link {
                        i,
                        o: oi,
                        group,
                        ci,
                        supporter,
                        chi,
                        cost: o.cost + pc,
                    });
                };
                match o.supporter {
                    OptionSupporter::Floor => {
                        // B_SP(i, floor) = B_C(i, floor class).
                        if let Some(c) = floor_class {
                            eq.push((vec![(v, 1.0), (b_c[i][c], -1.0)], 0.0));
                            by_ci[c].push((v, 1.0));
                            if floor_option == Some(oi) {
                                link(c, None, None, 0.0);
                            }
                        } else {
                            eq.push((vec![(v, 1.0)], 0.0));
                        }
                    }
                    OptionSupporter::Hidden { .. } => {
                        let mut link_row = vec![(v, -1.0)];
                        for (ci, row) in o.pair_cost.iter().enumerate() {
                            if let Some(&pc) = row.first()
                                && pc.is_finite()
                                && ci < by_ci.len()
                            {
                                let x = var(pc, &mut cost);
                                link_row.push((x, 1.0));
                                by_ci[ci].push((x, 1.0));
                                link(ci, None, Some(x), pc);
                            }
                        }
                        eq.push((link_row, 0.0));
                    }
                    OptionSupporter::Region { region: j, .. } => {
                        let mut link_row = vec![(v, -1.0)];
                        let classes_j = p.regions.get(j).map_or(0, |rj| rj.classes.len());
                        for (ci, row) in o.pair_cost.iter().enumerate() {
                            for (cj, &pc) in row.iter().enumerate() {
                                if pc.is_finite() && ci < by_ci.len() && cj < classes_j {
                                    let x = var(pc, &mut cost);
                                    link_row.push((x, 1.0));
                                    by_ci[ci].push((x, 1.0));
                                    by_cj.entry((j, cj)).or_default().push((x, 1.0));
                                    link(ci, Some((j, cj)), Some(x), pc);
                                }
                            }
                        }
                        eq.push((link_row, 0.0));
                    }
                }
            }
            // Every class gets its row: a class no option can carry is ruled out.
            for (ci, mut row) in by_ci.into_iter().enumerate() {
                row.push((b_c[i][ci], -1.0));
                eq.push((row, 0.0));
            }
            for ((j, cj), mut row) in by_cj {
                row.push((b_c[j][cj], -1.0));
                ineq.push((row, 0.0));
            }
            // One supporter, one class.
            eq.push((opts.iter().map(|&v| (v, 1.0)).collect(), 1.0));
            eq.push((b_c[i].iter().map(|&v| (v, 1.0)).collect(), 1.0));
            // A region whose floor class has no floor option cannot take the floor class.
            if !r
                .options
                .iter()
                .any(|o| matches!(o.supporter, OptionSupporter::Floor))
            {
                for c in (0..r.classes.len()).filter(|&c| p.is_floor_class(i, c)) {
                    eq.push((vec![(b_c[i][c], 1.0)], 0.0));
                }
            }
            b_sp.push(opts);
        }
        // Stable: within a key, links stay in option order (the cheapest first option wins).
        links.sort_by_key(Link::key);
        Self {
            b_sp,
            b_c,
            cost,
            eq,
            ineq,
            links,
            floor,
            reducible,
        }
    }

    /// The same LP, always solved in the full form (the reference for tests and benches).
    #[must_use]
    pub fn full_form(mut self) -> Self {
        self.reducible = false;
        self
    }

    #[must_use]
    pub fn variables(&self) -> usize {
        self.cost.len()
    }

    /// Equality and inequality rows, without the bounds x >= 0.
    #[must_use]
    pub fn constraints(&self) -> usize {
        self.eq.len() + self.ineq.len()
    }

    #[must_use]
    pub fn b_sp(&self, i: usize, o: usize) -> Var {
        self.b_sp[i][o]
    }

    #[must_use]
    pub fn b_c(&self, i: usize, c: usize) -> Var {
        self.b_c[i][c]
    }

    /// Solves the relaxation in the full form of the module's doc, with some variables
    /// fixed: the reference that [`Lp::solve`]'s reduced form is tested against, and its
    /// fallback where a fix is not on a B_SP or B_C variable or not 0 or 1.
    pub fn solve_full(&self, fixes: &[Fix]) -> Result<LpSolution, LpError> {
        let n = self.cost.len();
        let (mut rows, mut cols, mut vals, mut b) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut m = 0;
        let mut push = |row: &[(Var, f64)], rhs: f64, m: &mut usize| {
            for &(v, a) in row {
                rows.push(*m);
                cols.push(v);
                vals.push(a);
            }
            b.push(rhs);
            *m += 1;
        };
        for (row, rhs) in &self.eq {
            push(row, *rhs, &mut m);
        }
        for f in fixes {
            push(&[(f.var, 1.0)], f.value, &mut m);
        }
        let n_eq = m;
        for (row, rhs) in &self.ineq {
            push(row, *rhs, &mut m);
        }
        let s = run_clarabel(
            RowForm {
                m,
                n,
                n_eq,
                triplets: (rows, cols, vals),
                b,
            },
            &self.cost,
            false,
        )?;
        Ok(LpSolution {
            stats: LpStats {
                variables: n,
                constraints: self.constraints() + fixes.len(),
                ..s.stats
            },
            ..s
        })
    }

    /// Solves the relaxation with some variables fixed, in a reduced form with the same
    /// optimum (NOTES 4's constraints, presolved): B_SP(i, o) is the sum of its chi, so it
    /// and its link row go, and with them the one-supporter row (the class rows sum to it);
    /// the two support types of one supporter (and of the hidden supporter) then have the
    /// same column, so only the cheaper is kept; a chi whose class or supporter class is
    /// ruled out (by a fix, by the floor rule) is dropped, and a fix to 1 rules out the
    /// other options or classes of its region; a supporter's column dearer than the hidden
    /// supporter's (or the floor's) under the same class of the region is dropped (no
    /// optimum uses it: the hidden column sits in the same class row and in no other). What is left: B_C and one column per kept
    /// (region, supporter, c_i, c_j), about a third of the full form's rows and columns. The
    /// solution is given back in the full form's variables.
    pub fn solve(&self, fixes: &[Fix]) -> Result<LpSolution, LpError> {
        if !self.reducible {
            return self.solve_full(fixes);
        }
        let kinds = self.kinds();
        let n_regions = self.b_c.len();
        let mut option_ok: Vec<Vec<bool>> = self.b_sp.iter().map(|o| vec![true; o.len()]).collect();
        let mut class_ok: Vec<Vec<bool>> = self.b_c.iter().map(|c| vec![true; c.len()]).collect();
        for f in fixes {
            let one = if f.value == 1.0 {
                true
            } else if f.value == 0.0 {
                false
            } else {
                return self.solve_full(fixes);
            };
            match kinds.get(f.var) {
                Some(VarKind::Option(i, o)) => rule_out(&mut option_ok[*i], *o, one),
                Some(VarKind::Class(i, c)) => rule_out(&mut class_ok[*i], *c, one),
                _ => return self.solve_full(fixes),
            }
        }
        // The floor rule: B_SP(i, floor) = B_C(i, floor class), and without one of them
        // the other is 0.
        for (i, &(fo, fc)) in self.floor.iter().enumerate() {
            match (fo, fc) {
                (Some(o), Some(c)) => {
                    let both = option_ok[i][o] && class_ok[i][c];
                    option_ok[i][o] = both;
                    class_ok[i][c] = both;
                }
                (Some(o), None) => option_ok[i][o] = false,
                (None, Some(c)) => class_ok[i][c] = false,
                (None, None) => {}
            }
        }
        // Columns: B_C first, then the cheapest allowed link of each key.
        let mut col_bc: Vec<Vec<Option<usize>>> = Vec::with_capacity(n_regions);
        let mut cost = Vec::new();
        for (i, classes) in self.b_c.iter().enumerate() {
            col_bc.push(
                (0..classes.len())
                    .map(|c| {
                        class_ok[i][c].then(|| {
                            cost.push(self.cost[classes[c]]);
                            cost.len() - 1
                        })
                    })
                    .collect(),
            );
        }
        let n_bc = cost.len();
        let mut columns: Vec<&Link> = Vec::new();
        // Per class of the region in hand: its cheapest column without a supporter region.
        let (mut free, mut free_region) = (Vec::new(), usize::MAX);
        let mut k = 0;
        while k < self.links.len() {
            let key = self.links[k].key();
            let mut best: Option<&Link> = None;
            while k < self.links.len() && self.links[k].key() == key {
                let l = &self.links[k];
                k += 1;
                let floor_chi =
                    l.group != 0 && self.floor[l.i].0.is_some() && self.floor[l.i].1 == Some(l.ci);
                let ok = option_ok[l.i][l.o]
                    && class_ok[l.i][l.ci]
                    && !floor_chi
                    && l.supporter.is_none_or(|(j, cj)| class_ok[j][cj]);
                if ok && best.is_none_or(|b| l.cost < b.cost) {
                    best = Some(l);
                }
            }
            let Some(l) = best else { continue };
            // Links are ordered by region, then floor and hidden before region supporters.
            if l.i != free_region {
                free_region = l.i;
                free.clear();
                free.resize(self.b_c[l.i].len(), f64::INFINITY);
            }
            if l.supporter.is_none() {
                free[l.ci] = free[l.ci].min(l.cost);
            } else if l.cost > free[l.ci] + 1e-9 {
                // Dominated by the hidden supporter (or the floor) under the same class:
                // that column sits in the same class row and in no supporter row, so moving
                // any weight onto it keeps every row and lowers the cost; no optimum uses
                // this one.
                continue;
            }
            columns.push(l);
            cost.push(l.cost);
        }
        let n = cost.len();
        // A region without any column cannot choose a supporter.
        let mut has_column = vec![false; n_regions];
        for l in &columns {
            has_column[l.i] = true;
        }
        if has_column.contains(&false) {
            return Err(LpError::Infeasible);
        }
        let (mut rows, mut cols, mut vals, mut b) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut m = 0;
        // One class per region.
        for bc in &col_bc {
            for v in bc.iter().flatten() {
                rows.push(m);
                cols.push(*v);
                vals.push(1.0);
            }
            b.push(1.0);
            m += 1;
        }
        // The supported side: per (i, c_i), its columns sum to B_C(i, c_i).
        let mut class_row: Vec<Vec<Option<usize>>> = Vec::with_capacity(n_regions);
        for bc in &col_bc {
            class_row.push(
                bc.iter()
                    .map(|v| {
                        v.map(|v| {
                            rows.push(m);
                            cols.push(v);
                            vals.push(-1.0);
                            b.push(0.0);
                            m += 1;
                            m - 1
                        })
                    })
                    .collect(),
            );
        }
        for (k, l) in columns.iter().enumerate() {
            if let Some(r) = class_row[l.i][l.ci] {
                rows.push(r);
                cols.push(n_bc + k);
                vals.push(1.0);
            }
        }
        let n_eq = m;
        // The supporter side: per (i, j, c_j), over c_i and both types, at most B_C(j, c_j).
        let mut supporter_rows: std::collections::BTreeMap<(usize, usize, usize), usize> =
            std::collections::BTreeMap::new();
        for (k, l) in columns.iter().enumerate() {
            if let Some((j, cj)) = l.supporter {
                let r = *supporter_rows.entry((l.i, j, cj)).or_insert_with(|| {
                    if let Some(v) = col_bc[j][cj] {
                        rows.push(m);
                        cols.push(v);
                        vals.push(-1.0);
                    }
                    b.push(0.0);
                    m += 1;
                    m - 1
                });
                rows.push(r);
                cols.push(n_bc + k);
                vals.push(1.0);
            }
        }
        let form = RowForm {
            m,
            n,
            n_eq,
            triplets: (rows, cols, vals),
            b,
        };
        let s = match run_simplex(&form, &cost) {
            Ok(s) => s,
            Err(LpError::Infeasible) => return Err(LpError::Infeasible),
            // Gaps of 1e-10 rather than clarabel's 1e-8: the full form's many bound rows
            // hold its near-zero variables nearer zero, and integrality is read at 1e-6.
            Err(LpError::Solver(_)) => run_clarabel(form, &cost, true)?,
        };
        // Back to the full form's variables.
        let mut x = vec![0.0; self.cost.len()];
        for (i, bc) in col_bc.iter().enumerate() {
            for (c, v) in bc.iter().enumerate() {
                if let Some(v) = v {
                    x[self.b_c[i][c]] = s.x[*v];
                }
            }
        }
        for (k, l) in columns.iter().enumerate() {
            let v = s.x[n_bc + k];
            x[self.b_sp[l.i][l.o]] += v;
            if let Some(chi) = l.chi {
                x[chi] = v;
            }
        }
        Ok(LpSolution {
            x,
            value: s.value,
            stats: LpStats {
                variables: self.cost.len(),
                constraints: self.constraints() + fixes.len(),
                ..s.stats
            },
        })
    }

    /// What each variable stands for.
    fn kinds(&self) -> Vec<VarKind> {
        let mut k = vec![VarKind::Chi; self.cost.len()];
        for (i, opts) in self.b_sp.iter().enumerate() {
            for (o, &v) in opts.iter().enumerate() {
                k[v] = VarKind::Option(i, o);
            }
        }
        for (i, classes) in self.b_c.iter().enumerate() {
            for (c, &v) in classes.iter().enumerate() {
                k[v] = VarKind::Class(i, c);
            }
        }
        k
    }

    /// The answer an LP solution encodes where it is integral (every region's B_SP and B_C
    /// within 1e-6 of 0 or 1), else `None`.
    #[must_use]
    pub fn integral(&self, x: &[f64]) -> Option<Assignment> {
        let mut a = Vec::with_capacity(self.b_sp.len());
        for (opts, classes) in self.b_sp.iter().zip(&self.b_c) {
            let o = opts.iter().position(|&v| x[v] > 1.0 - INTEGRAL)?;
            let c = classes.iter().position(|&v| x[v] > 1.0 - INTEGRAL)?;
            let fractional = opts
                .iter()
                .chain(classes)
                .any(|&v| x[v] > INTEGRAL && x[v] < 1.0 - INTEGRAL);
            if fractional {
                return None;
            }
            a.push((o, c));
        }
        Some(a)
    }

    /// The region with the most confident fractional choice and that choice (largest B_SP
    /// value below 1, with the region's largest B_C), for rounding; `None` if integral.
    fn most_confident_fractional(
        &self,
        x: &[f64],
        fixed: &[bool],
    ) -> Option<(usize, usize, usize)> {
        let mut best: Option<(usize, usize, usize, f64)> = None;
        for (i, (opts, classes)) in self.b_sp.iter().zip(&self.b_c).enumerate() {
            if fixed[i] {
                continue;
            }
            let frac = opts
                .iter()
                .chain(classes)
                .any(|&v| x[v] > INTEGRAL && x[v] < 1.0 - INTEGRAL);
            if !frac {
                continue;
            }
            let (o, vo) = argmax(opts.iter().map(|&v| x[v]));
            let (c, _) = argmax(classes.iter().map(|&v| x[v]));
            if best.is_none_or(|b| vo > b.3) {
                best = Some((i, o, c, vo));
            }
        }
        best.map(|(i, o, c, _)| (i, o, c))
    }
}

/// A fix of one of a region's choices: to 1 rules out the others, to 0 rules out itself.
fn rule_out(ok: &mut [bool], k: usize, one: bool) {
    if one {
        for (x, o) in ok.iter_mut().enumerate() {
            if x != k {
                *o = false;
            }
        }
    } else if let Some(o) = ok.get_mut(k) {
        *o = false;
    }
}

/// An LP min cost x subject to A x = b on the first `n_eq` rows, A x <= b on the rest,
/// and x >= 0; A as (row, column, value) triplets, `m` rows and `n` columns.
struct RowForm {
    m: usize,
    n: usize,
    n_eq: usize,
    triplets: (Vec<usize>, Vec<usize>, Vec<f64>),
    b: Vec<f64>,
}

/// The LP by clarabel's interior point method: the bounds x >= 0 become rows of the
/// nonnegative cone.
fn run_clarabel(form: RowForm, cost: &[f64], tight: bool) -> Result<LpSolution, LpError> {
    let RowForm {
        m,
        n,
        n_eq,
        triplets: (mut rows, mut cols, mut vals),
        mut b,
    } = form;
    for v in 0..n {
        rows.push(m + v);
        cols.push(v);
        vals.push(-1.0);
        b.push(0.0);
    }
    let m = m + n;
    let b = &b[..];
    let a = CscMatrix::new_from_triplets(m, n, rows, cols, vals);
    let p = CscMatrix::<f64>::zeros((n, n));
    let cones = [ZeroConeT(n_eq), NonnegativeConeT(m - n_eq)];
    let run = |refine: bool| -> Result<DefaultSolver<f64>, LpError> {
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(200)
            .iterative_refinement_enable(refine)
            .tol_gap_abs(if tight { 1e-10 } else { 1e-8 })
            .tol_gap_rel(if tight { 1e-10 } else { 1e-8 })
            .build()
            .map_err(|e| LpError::Solver(format!("{e:?}")))?;
        let mut solver = DefaultSolver::new(&p, cost, &a, b, &cones, settings)
            .map_err(|e| LpError::Solver(format!("{e:?}")))?;
        solver.solve();
        Ok(solver)
    };
    // Without iterative refinement first: on these 0/1 programs the KKT solves are
    // accurate enough, and refinement is over a third of the solve time. Anything short
    // of "solved" is solved again with clarabel's defaults.
    let mut solver = run(false)?;
    let mut seconds = solver.solution.solve_time;
    if solver.solution.status != SolverStatus::Solved {
        solver = run(true)?;
        seconds += solver.solution.solve_time;
    }
    let s = &solver.solution;
    let stats = LpStats {
        variables: n,
        constraints: m - n,
        iterations: s.iterations,
        solve_ms: seconds * 1000.0,
    };
    match s.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(LpSolution {
            x: s.x.clone(),
            value: s.obj_val,
            stats,
        }),
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            Err(LpError::Infeasible)
        }
        other => Err(LpError::Solver(format!("{other:?}"))),
    }
}

/// The simplex's wall-clock guard (see [`run_simplex`]).
const SIMPLEX_TIME_LIMIT: std::time::Duration = std::time::Duration::from_secs(5);

/// The LP by microlp's bounded-variable simplex (x in [0, 1]: every variable of the
/// reduced form is a 0/1 choice relaxed). An optimal vertex, where clarabel's interior
/// point gives the centre of the optimal face: the two agree where the optimum is unique.
fn run_simplex(form: &RowForm, cost: &[f64]) -> Result<LpSolution, LpError> {
    let t = std::time::Instant::now();
    let mut problem = microlp::Problem::new(microlp::OptimizationDirection::Minimize);
    // A guard, never reached on these programs (milliseconds): a solve that ran this long is
    // interrupted and the interior point answers instead.
    problem.set_time_limit(SIMPLEX_TIME_LIMIT);
    let vars: Vec<microlp::Variable> = cost
        .iter()
        .map(|&c| problem.add_var(c, (0.0, 1.0)))
        .collect();
    let (rows, cols, vals) = &form.triplets;
    let mut by_row: Vec<Vec<(microlp::Variable, f64)>> = vec![Vec::new(); form.m];
    for ((&r, &c), &v) in rows.iter().zip(cols).zip(vals) {
        by_row[r].push((vars[c], v));
    }
    for (r, terms) in by_row.into_iter().enumerate() {
        let op = if r < form.n_eq {
            microlp::ComparisonOp::Eq
        } else {
            microlp::ComparisonOp::Le
        };
        problem.add_constraint(terms, op, form.b[r]);
    }
    let solution = match problem.solve() {
        Ok(microlp::SolveOutcome::Solution(s)) => s,
        Ok(microlp::SolveOutcome::Interrupted(_)) => {
            return Err(LpError::Solver("the simplex was interrupted".into()));
        }
        Err(microlp::Error::Infeasible) => return Err(LpError::Infeasible),
        Err(e) => return Err(LpError::Solver(format!("simplex: {e}"))),
    };
    let x: Vec<f64> = vars
        .iter()
        .map(|&v| solution.var_value(v).clamp(0.0, 1.0))
        .collect();
    Ok(LpSolution {
        value: cost.iter().zip(&x).map(|(c, x)| c * x).sum(),
        x,
        stats: LpStats {
            variables: form.n,
            constraints: form.m,
            iterations: u32::try_from(solution.stats().lp_iterations).unwrap_or(u32::MAX),
            solve_ms: t.elapsed().as_secs_f64() * 1000.0,
        },
    })
}

fn argmax(it: impl Iterator<Item = f64>) -> (usize, f64) {
    let mut best = (0, f64::NEG_INFINITY);
    for (k, v) in it.enumerate() {
        if v > best.1 {
            best = (k, v);
        }
    }
    best
}

/// How the answer was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Optimality {
    /// The LP optimum was integral: the exact optimum of the integer program.
    Integral,
    /// Rounded from a fractional LP optimum; the gap to the LP bound is reported.
    Rounded,
    /// Proven optimal by branch and bound.
    Exact,
    /// The LP gave no solution: the answer is a fallback (every region on a hidden
    /// supporter), not an inference, and its energy and bound mean nothing.
    Failed,
}

/// The result of solving a problem.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Solved {
    pub assignment: Assignment,
    pub energy: f64,
    /// The LP relaxation's optimum: a lower bound of the integer optimum.
    pub lp_bound: f64,
    pub optimality: Optimality,
    /// LP solves done (rounding and branching re-solve).
    pub solves: usize,
    /// The first (full) LP's size, iterations and time; `solve_ms` sums every solve.
    pub stats: LpStats,
}

/// Solves the relaxation and rounds where it is fractional: fix the most confident
/// fractional region's supporter and class, re-solve, repeat. `fixes` are held fixed
/// throughout (for example the user's edits).
pub fn solve_rounded(p: &SupportProblem, lp: &Lp, fixes: &[Fix]) -> Result<Solved, LpError> {
    if p.regions.is_empty() {
        return Ok(Solved {
            assignment: Vec::new(),
            energy: 0.0,
            lp_bound: 0.0,
            optimality: Optimality::Integral,
            solves: 0,
            stats: LpStats::default(),
        });
    }
    let first = lp.solve(fixes)?;
    let mut stats = first.stats;
    let bound = first.value;
    let mut solves = 1;
    if let Some(a) = lp.integral(&first.x)
        && let Some(e) = p.energy(&a)
    {
        return Ok(Solved {
            assignment: a,
            energy: e.total(),
            lp_bound: bound,
            optimality: Optimality::Integral,
            solves,
            stats,
        });
    }
    let mut fixed = vec![false; p.regions.len()];
    let mut all_fixes = fixes.to_vec();
    let mut x = first.x;
    loop {
        if let Some(a) = lp.integral(&x)
            && let Some(e) = p.energy(&a)
        {
            return Ok(Solved {
                assignment: a,
                energy: e.total(),
                lp_bound: bound,
                optimality: Optimality::Rounded,
                solves,
                stats,
            });
        }
        let Some((i, o, c)) = lp.most_confident_fractional(&x, &fixed) else {
            return Err(LpError::Solver(
                "rounding found no fractional region to fix".into(),
            ));
        };
        fixed[i] = true;
        all_fixes.push(Fix {
            var: lp.b_sp(i, o),
            value: 1.0,
        });
        all_fixes.push(Fix {
            var: lp.b_c(i, c),
            value: 1.0,
        });
        match lp.solve(&all_fixes) {
            Ok(s) => {
                solves += 1;
                stats.solve_ms += s.stats.solve_ms;
                x = s.x;
            }
            Err(LpError::Infeasible) => {
                // The class choice clashed (with a pair prior or the floor rule): keep the
                // supporter, let the LP choose the class.
                all_fixes.pop();
                let s = lp.solve(&all_fixes)?;
                solves += 2;
                stats.solve_ms += s.stats.solve_ms;
                x = s.x;
            }
            Err(e) => return Err(e),
        }
    }
}

/// The exact optimum of the integer program by depth-first branch and bound over the LP,
/// starting from the rounded answer as incumbent.
pub fn solve_exact(p: &SupportProblem, lp: &Lp, fixes: &[Fix]) -> Result<Solved, LpError> {
    let start = solve_rounded(p, lp, fixes)?;
    if start.optimality == Optimality::Integral {
        return Ok(start);
    }
    let mut best = (start.assignment.clone(), start.energy);
    let mut solves = start.solves;
    let mut stats = start.stats;
    let mut stack: Vec<Vec<Fix>> = vec![fixes.to_vec()];
    while let Some(fx) = stack.pop() {
        let s = match lp.solve(&fx) {
            Ok(s) => s,
            Err(LpError::Infeasible) => continue,
            Err(e) => return Err(e),
        };
        solves += 1;
        stats.solve_ms += s.stats.solve_ms;
        if s.value >= best.1 - 1e-7 {
            continue;
        }
        if let Some(a) = lp.integral(&s.x)
            && let Some(e) = p.energy(&a)
        {
            if e.total() < best.1 {
                best = (a, e.total());
            }
            continue;
        }
        // Branch on the most fractional B_SP or B_C variable.
        let mut pick: Option<(Var, f64)> = None;
        for v in lp.b_sp.iter().flatten().chain(lp.b_c.iter().flatten()) {
            let d = (s.x[*v] - 0.5).abs();
            if s.x[*v] > INTEGRAL && s.x[*v] < 1.0 - INTEGRAL && pick.is_none_or(|p| d < p.1) {
                pick = Some((*v, d));
            }
        }
        let Some((v, _)) = pick else {
            // Integral in B but the energy rejected it: a numerical corner; skip.
            continue;
        };
        let mut zero = fx.clone();
        zero.push(Fix { var: v, value: 0.0 });
        let mut one = fx;
        one.push(Fix { var: v, value: 1.0 });
        stack.push(zero);
        stack.push(one);
    }
    Ok(Solved {
        assignment: best.0,
        energy: best.1,
        lp_bound: start.lp_bound,
        optimality: Optimality::Exact,
        solves,
        stats,
    })
}

#[cfg(test)]
mod tests {
    use super::{LpError, RowForm, run_clarabel, run_simplex};
    use crate::synth::rng::Rng;

    /// The simplex and the interior point (the reduced form's fallback) agree on random LPs
    /// over the simplex sum x = 1 with a few random rows a x <= b: the same optimum value,
    /// or both infeasible.
    #[test]
    fn simplex_and_interior_point_find_the_same_optimum() {
        let mut rng = Rng::new(3);
        let (mut solved, mut infeasible) = (0, 0);
        for case in 0..300 {
            let n = rng.int(2, 12);
            let extra = rng.int(0, 4);
            let (mut rows, mut cols, mut vals, mut b) =
                (Vec::new(), Vec::new(), Vec::new(), vec![1.0]);
            for v in 0..n {
                rows.push(0);
                cols.push(v);
                vals.push(1.0);
            }
            for r in 1..=extra {
                for v in 0..n {
                    if rng.chance(0.6) {
                        rows.push(r);
                        cols.push(v);
                        vals.push(rng.range(-1.0, 1.0));
                    }
                }
                b.push(rng.range(-0.3, 0.6));
            }
            // Costs on a coarse grid, so that ties (a face of optima) are common.
            let cost: Vec<f64> = (0..n)
                .map(|_| [0.0, 0.5, 1.0, 1.5, 2.0][rng.int(0, 4)])
                .collect();
            let form = || RowForm {
                m: 1 + extra,
                n,
                n_eq: 1,
                triplets: (rows.clone(), cols.clone(), vals.clone()),
                b: b.clone(),
            };
            match (
                run_simplex(&form(), &cost),
                run_clarabel(form(), &cost, true),
            ) {
                (Ok(s), Ok(c)) => {
                    solved += 1;
                    assert!(
                        (s.value - c.value).abs() < 1e-6,
                        "case {case}: simplex {} against interior point {}",
                        s.value,
                        c.value
                    );
                    let sum: f64 = s.x.iter().sum();
                    assert!((sum - 1.0).abs() < 1e-7, "case {case}: sum {sum}");
                }
                (Err(LpError::Infeasible), Err(LpError::Infeasible)) => infeasible += 1,
                (s, c) => panic!(
                    "case {case}: simplex {:?}, interior point {:?}",
                    s.map(|s| s.value),
                    c.map(|c| c.value)
                ),
            }
        }
        assert!(
            solved > 100 && infeasible > 10,
            "{solved} solved, {infeasible} infeasible"
        );
    }
}
