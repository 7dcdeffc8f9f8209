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
