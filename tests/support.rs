//! Support inference: the LP and its rounding against brute force on small random problems,
//! and bad input.

use support_graph::frame::support::SupportType;
use support_graph::support::lp::{Lp, Optimality, solve_exact, solve_rounded};
use support_graph::support::problem::{
    OptionSupporter, ProblemRegion, SupportOption, SupportProblem,
};
use support_graph::synth::rng::Rng;

const FLOOR: u16 = 1;

/// A random problem of `n` regions with up to 3 classes each; some pair costs infinite.
fn random_problem(rng: &mut Rng, n: usize) -> SupportProblem {
    let mut regions = Vec::new();
    let classes: Vec<Vec<(u16, f64)>> = (0..n)
        .map(|i| {
            let k = rng.int(1, 3);
            let mut ids: Vec<u16> = Vec::new();
            // Region 0 may be the floor.
            if i == 0 && rng.chance(0.7) {
                ids.push(FLOOR);
            }
            while ids.len() < k {
                let c = rng.int(2, 8) as u16;
                if !ids.contains(&c) {
                    ids.push(c);
                }
            }
            ids.into_iter().map(|c| (c, rng.range(0.0, 3.0))).collect()
        })
        .collect();
    for i in 0..n {
        let mut options = Vec::new();
        if classes[i].iter().any(|c| c.0 == FLOOR) {
            options.push(SupportOption {
                supporter: OptionSupporter::Floor,
                cost: rng.range(0.0, 1.0),
                pair_cost: Vec::new(),
            });
        }
        for t in [SupportType::Below, SupportType::Behind] {
            options.push(SupportOption {
                supporter: OptionSupporter::Hidden { support_type: t },
                cost: rng.range(1.0, 5.0),
                pair_cost: classes[i]
                    .iter()
                    .map(|_| vec![rng.range(0.0, 2.0)])
                    .collect(),
            });
        }
        for j in 0..n {
            if j == i || rng.chance(0.3) {
                continue;
            }
            let t = if rng.chance(0.5) {
                SupportType::Below
            } else {
                SupportType::Behind
            };
            options.push(SupportOption {
                supporter: OptionSupporter::Region {
                    region: j,
                    support_type: t,
                },
                cost: rng.range(0.0, 4.0),
                pair_cost: classes[i]
                    .iter()
                    .map(|_| {
                        classes[j]
                            .iter()
                            .map(|_| {
                                if rng.chance(0.15) {
                                    f64::INFINITY
                                } else {
                                    rng.range(0.0, 3.0)
                                }
                            })
                            .collect()
                    })
                    .collect(),
            });
        }
        regions.push(ProblemRegion {
            classes: classes[i].clone(),
            options,
        });
    }
    SupportProblem {
        regions,
        floor_class: FLOOR,
    }
}

#[test]
fn exact_equals_brute_force_and_rounding_is_never_below_the_bound() {
    let mut rng = Rng::new(42);
    let (mut integral, mut cases) = (0, 0);
    for case in 0..300 {
        let n = 1 + case % 5;
        let p = random_problem(&mut rng, n);
        let Some((_, brute)) = p.brute_force() else {
            continue;
        };
        cases += 1;
        let lp = Lp::new(&p);
        let rounded = solve_rounded(&p, &lp, &[]).unwrap();
        assert!(
            rounded.energy >= rounded.lp_bound - 1e-6,
            "case {case}: rounded {} below bound {}",
            rounded.energy,
            rounded.lp_bound
        );
        assert!(
            rounded.energy >= brute - 1e-6,
            "case {case}: rounded {} below the optimum {brute}",
            rounded.energy
        );
        assert!(
            rounded.lp_bound <= brute + 1e-6,
            "case {case}: bound above the optimum"
        );
        let e = p.energy(&rounded.assignment).unwrap();
        assert!((e.total() - rounded.energy).abs() < 1e-9);
        if rounded.optimality == Optimality::Integral {
            integral += 1;
            assert!(
                (rounded.energy - brute).abs() < 1e-6,
                "case {case}: integral LP {} but optimum {brute}",
                rounded.energy
            );
        }
        let exact = solve_exact(&p, &lp, &[]).unwrap();
        assert!(
            (exact.energy - brute).abs() < 1e-6,
            "case {case}: exact {} vs brute force {brute}",
            exact.energy
        );
    }
    assert!(cases > 250, "{cases}");
    println!("{integral} of {cases} LP optima integral");
}

#[test]
fn one_region_and_no_regions() {
    let p = SupportProblem {
        regions: Vec::new(),
        floor_class: FLOOR,
    };
    let lp = Lp::new(&p);
    let s = solve_rounded(&p, &lp, &[]).unwrap();
    assert!(s.assignment.is_empty());
    let mut rng = Rng::new(1);
    let p = random_problem(&mut rng, 1);
    let lp = Lp::new(&p);
    let s = solve_rounded(&p, &lp, &[]).unwrap();
    assert_eq!(s.assignment.len(), 1);
}

/// A region whose cheap class (b) cannot be supported by anything, and whose supported class
/// (a) is dear: the integer optimum pays for a. The per-option form of the marginalisation
/// (sum over c_j of chi <= B_C(i, c_i) for each supporter option) lets the LP put half of B_C
/// on b while both options' chi use a, a bound of 2.25 below the optimum 3; the tight form of
/// NOTES 4 (summed over the supporters, equal to B_C) gives the optimum, integral. (The two
/// options' costs differ so that the optimum is unique.)
#[test]
fn the_tight_marginalisation_closes_the_per_option_gap() {
    let hidden = || SupportOption {
        supporter: OptionSupporter::Hidden {
            support_type: SupportType::Below,
        },
        cost: 0.0,
        pair_cost: vec![vec![0.0]],
    };
    let on = |region, cost| SupportOption {
        supporter: OptionSupporter::Region {
            region,
            support_type: SupportType::Below,
        },
        cost,
        pair_cost: vec![vec![0.0], vec![f64::INFINITY]],
    };
    let p = SupportProblem {
        regions: vec![
            ProblemRegion {
                classes: vec![(4, 2.0), (5, 0.0)],
                options: vec![on(1, 1.0), on(2, 1.5)],
            },
            ProblemRegion {
                classes: vec![(2, 0.0)],
                options: vec![hidden()],
            },
            ProblemRegion {
                classes: vec![(3, 0.0)],
                options: vec![hidden()],
            },
        ],
        floor_class: FLOOR,
    };
    let (_, brute) = p.brute_force().unwrap();
    assert!((brute - 3.0).abs() < 1e-9, "{brute}");
    let lp = Lp::new(&p);
    let s = solve_rounded(&p, &lp, &[]).unwrap();
    assert!(
        (s.lp_bound - brute).abs() < 1e-6,
        "LP bound {} below the optimum {brute}",
        s.lp_bound
    );
    assert_eq!(s.optimality, Optimality::Integral);
    assert!((s.energy - brute).abs() < 1e-6);
}

/// The mirror constraint summed over both support types: region 0 can rest on region 1 from
/// below or from behind, either only if region 1 is of the dear class 2 (its cheap class 3
/// supports nothing). A per-option mirror (sum over c_i of chi <= B_C(j, c_j) for each option)
/// lets half of each type use class 2 while region 1 pays half of it, a bound of 1.25 below the
/// optimum 2; summed over the types by region j (at most one holds) the LP gives the optimum.
#[test]
fn the_supporter_class_is_one_class_over_both_support_types() {
    let on = |support_type, cost| SupportOption {
        supporter: OptionSupporter::Region {
            region: 1,
            support_type,
        },
        cost,
        pair_cost: vec![vec![0.0, f64::INFINITY]],
    };
    let hidden = |cost, classes: usize| SupportOption {
        supporter: OptionSupporter::Hidden {
            support_type: SupportType::Below,
        },
        cost,
        pair_cost: vec![vec![0.0]; classes],
    };
    let p = SupportProblem {
        regions: vec![
            ProblemRegion {
                classes: vec![(4, 0.0)],
                options: vec![
                    on(SupportType::Below, 0.0),
                    on(SupportType::Behind, 0.5),
                    hidden(5.0, 1),
                ],
            },
            ProblemRegion {
                classes: vec![(2, 2.0), (3, 0.0)],
                options: vec![hidden(0.0, 2)],
            },
        ],
        floor_class: FLOOR,
    };
    let (_, brute) = p.brute_force().unwrap();
    assert!((brute - 2.0).abs() < 1e-9, "{brute}");
    let lp = Lp::new(&p);
    let s = solve_rounded(&p, &lp, &[]).unwrap();
    assert!(
        (s.lp_bound - brute).abs() < 1e-6,
        "LP bound {} below the optimum {brute}",
        s.lp_bound
    );
    assert_eq!(s.optimality, Optimality::Integral);
}

/// A random problem shaped like the energy's: both support types for each supporter (with
/// their own costs), up to three classes with the floor class possible for several regions,
/// some impossible pairs (behind the floor among them).
fn random_two_type_problem(rng: &mut Rng, n: usize) -> SupportProblem {
    let classes: Vec<Vec<(u16, f64)>> = (0..n)
        .map(|_| {
            let k = rng.int(1, 3);
            let mut ids: Vec<u16> = Vec::new();
            if rng.chance(0.3) {
                ids.push(FLOOR);
            }
            while ids.len() < k {
                let c = rng.int(2, 6) as u16;
                if !ids.contains(&c) {
                    ids.push(c);
                }
            }
            ids.into_iter().map(|c| (c, rng.range(0.0, 2.0))).collect()
        })
        .collect();
    let regions = (0..n)
        .map(|i| {
            let mut options = Vec::new();
            if classes[i].iter().any(|c| c.0 == FLOOR) && rng.chance(0.8) {
                options.push(SupportOption {
                    supporter: OptionSupporter::Floor,
                    cost: 0.0,
                    pair_cost: Vec::new(),
                });
            }
            for t in [SupportType::Below, SupportType::Behind] {
                options.push(SupportOption {
                    supporter: OptionSupporter::Hidden { support_type: t },
                    cost: rng.range(2.0, 6.0),
                    pair_cost: classes[i]
                        .iter()
                        .map(|_| vec![rng.range(0.0, 1.0)])
                        .collect(),
                });
            }
            for j in (0..n).filter(|&j| j != i) {
                for t in [SupportType::Below, SupportType::Behind] {
                    if rng.chance(0.2) {
                        continue;
                    }
                    let pair_cost = classes[i]
                        .iter()
                        .map(|_| {
                            classes[j]
                                .iter()
                                .map(|&(cj, _)| {
                                    if (cj == FLOOR && t == SupportType::Behind) || rng.chance(0.1)
                                    {
                                        f64::INFINITY
                                    } else {
                                        rng.range(0.0, 2.0)
                                    }
                                })
                                .collect()
                        })
                        .collect();
                    options.push(SupportOption {
                        supporter: OptionSupporter::Region {
                            region: j,
                            support_type: t,
                        },
                        cost: rng.range(0.0, 3.0),
                        pair_cost,
                    });
                }
            }
            ProblemRegion {
                classes: classes[i].clone(),
                options,
            }
        })
        .collect();
    SupportProblem {
        regions,
        floor_class: FLOOR,
    }
}

/// The reduced form of `Lp::solve` against the full form it presolves: the same LP optimum
/// (or the same infeasibility) under random fixes of B_SP and B_C to 0 or 1 (the fixes of
/// rounding and branching, infeasible ones among them), the same integral answers' energy,
/// and on fractional optima the same exact optimum by branch and bound.
#[test]
fn the_reduced_lp_has_the_full_forms_optimum() {
    let mut rng = Rng::new(7);
    let (mut fractional, mut infeasible, mut fixed_solves) = (0, 0, 0);
    let (mut rounded_apart, mut optimality_apart) = (0, 0);
    for case in 0..400 {
        let n = 1 + case % 7;
        let p = random_two_type_problem(&mut rng, n);
        let lp = Lp::new(&p);
        let full = Lp::new(&p).full_form();
        let (Ok(r), Ok(f)) = (solve_rounded(&p, &lp, &[]), solve_rounded(&p, &full, &[])) else {
            assert_eq!(
                solve_rounded(&p, &lp, &[]).is_ok(),
                solve_rounded(&p, &full, &[]).is_ok(),
                "case {case}"
            );
            continue;
        };
        assert!(
            (r.lp_bound - f.lp_bound).abs() < 1e-6,
            "case {case}: bound {} vs {}",
            r.lp_bound,
            f.lp_bound
        );
        // Integrality is read at 1e-6, which an interior point's last iterate may miss by a
        // little in either form (a near-integral optimum then goes through rounding, which
        // reaches the same answer).
        optimality_apart += usize::from(r.optimality != f.optimality);
        if r.optimality == Optimality::Integral || f.optimality == Optimality::Integral {
            assert!(
                (r.energy - f.energy).abs() < 1e-6,
                "case {case}: integral energy {} vs {}",
                r.energy,
                f.energy
            );
        } else {
            // A fractional optimum need not be unique: the interior point ends at another
            // point of the optimal face, and rounding may take another path. Both stay at
            // or above the exact optimum, which both forms reach.
            fractional += 1;
            rounded_apart += usize::from((r.energy - f.energy).abs() > 1e-6);
            let (er, ef) = (
                solve_exact(&p, &lp, &[]).unwrap(),
                solve_exact(&p, &full, &[]).unwrap(),
            );
            assert!(
                (er.energy - ef.energy).abs() < 1e-6,
                "case {case}: exact {} vs {}",
                er.energy,
                ef.energy
            );
            assert!(r.energy >= er.energy - 1e-6 && f.energy >= ef.energy - 1e-6);
        }
        // Random fixes: a supporter or a class of a few regions set to 1 or ruled out.
        for _ in 0..4 {
            let mut fixes = Vec::new();
            for _ in 0..rng.int(1, 3) {
                let i = rng.int(0, n - 1);
                let value = if rng.chance(0.6) { 1.0 } else { 0.0 };
                let var = if rng.chance(0.5) {
                    lp.b_sp(i, rng.int(0, p.regions[i].options.len() - 1))
                } else {
                    lp.b_c(i, rng.int(0, p.regions[i].classes.len() - 1))
                };
                fixes.push(support_graph::support::lp::Fix { var, value });
            }
            fixed_solves += 1;
            match (lp.solve(&fixes), full.solve(&fixes)) {
                (Ok(a), Ok(b)) => assert!(
                    (a.value - b.value).abs() < 1e-6,
                    "case {case} {fixes:?}: {} vs {}",
                    a.value,
                    b.value
                ),
                (Err(a), Err(b)) => {
                    assert_eq!(a, b, "case {case} {fixes:?}");
                    infeasible += 1;
                }
                (a, b) => panic!(
                    "case {case} {fixes:?}: reduced {:?} full {:?}",
                    a.map(|s| s.value),
                    b.map(|s| s.value)
                ),
            }
        }
    }
    println!(
        "{fractional} fractional optima ({rounded_apart} rounded to another energy), \
         {optimality_apart} read integral by one form only, \
         {infeasible} of {fixed_solves} fixed LPs infeasible"
    );
    assert!(fractional >= 10, "{fractional}");
    assert!(infeasible >= 50, "{infeasible}");
}
