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
