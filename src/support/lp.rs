//! The integer program of the support problem in the paper's over-complete form, its LP
//! relaxation solved with clarabel, rounding, and branch and bound for the exact optimum.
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
    #[error("clarabel stopped: {0}")]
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
        for (i, r) in p.regions.iter().enumerate() {
            let mut opts = Vec::with_capacity(r.options.len());
            // The supported side, per class of i, over every option (NOTES 4).
            let mut by_ci: Vec<Vec<(Var, f64)>> = vec![Vec::new(); r.classes.len()];
            // The supporter side, per (supporter region, its class), over both types.
            let mut by_cj: std::collections::BTreeMap<(usize, usize), Vec<(Var, f64)>> =
                std::collections::BTreeMap::new();
            for o in &r.options {
                let v = var(o.cost, &mut cost);
                opts.push(v);
                match o.supporter {
                    OptionSupporter::Floor => {
                        // B_SP(i, floor) = B_C(i, floor class).
                        if let Some(c) = (0..r.classes.len()).find(|&c| p.is_floor_class(i, c)) {
                            eq.push((vec![(v, 1.0), (b_c[i][c], -1.0)], 0.0));
                            by_ci[c].push((v, 1.0));
                        } else {
                            eq.push((vec![(v, 1.0)], 0.0));
                        }
                    }
                    OptionSupporter::Hidden { .. } => {
                        let mut link = vec![(v, -1.0)];
                        for (ci, row) in o.pair_cost.iter().enumerate() {
                            if let Some(&pc) = row.first()
                                && pc.is_finite()
                                && ci < by_ci.len()
                            {
                                let x = var(pc, &mut cost);
                                link.push((x, 1.0));
                                by_ci[ci].push((x, 1.0));
                            }
                        }
                        eq.push((link, 0.0));
                    }
                    OptionSupporter::Region { region: j, .. } => {
                        let mut link = vec![(v, -1.0)];
                        let classes_j = p.regions.get(j).map_or(0, |rj| rj.classes.len());
                        for (ci, row) in o.pair_cost.iter().enumerate() {
                            for (cj, &pc) in row.iter().enumerate() {
                                if pc.is_finite() && ci < by_ci.len() && cj < classes_j {
                                    let x = var(pc, &mut cost);
                                    link.push((x, 1.0));
                                    by_ci[ci].push((x, 1.0));
                                    by_cj.entry((j, cj)).or_default().push((x, 1.0));
                                }
                            }
                        }
                        eq.push((link, 0.0));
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
        Self {
            b_sp,
            b_c,
            cost,
            eq,
            ineq,
        }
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

    /// Solves the relaxation with some variables fixed.
    pub fn solve(&self, fixes: &[Fix]) -> Result<LpSolution, LpError> {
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
        for v in 0..n {
            push(&[(v, -1.0)], 0.0, &mut m);
        }
        let a = CscMatrix::new_from_triplets(m, n, rows, cols, vals);
        let p = CscMatrix::<f64>::zeros((n, n));
        let cones = [ZeroConeT(n_eq), NonnegativeConeT(m - n_eq)];
        let run = |refine: bool| -> Result<DefaultSolver<f64>, LpError> {
            let settings = DefaultSettingsBuilder::default()
                .verbose(false)
                .max_iter(200)
                .iterative_refinement_enable(refine)
                .build()
                .map_err(|e| LpError::Solver(format!("{e:?}")))?;
            let mut solver = DefaultSolver::new(&p, &self.cost, &a, &b, &cones, settings)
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
            constraints: self.constraints() + fixes.len(),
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
