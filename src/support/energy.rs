//! The energy of the paper's Section 4 turned into a [`SupportProblem`], and inference on one
//! frame: E(S, ST, C) = E_SP + E_C + E_PC with
//! - E_SP = -sum_i log D_SP(F_SP(i, S_i) | ST_i),
//! - E_C = -sum_i log(P_Ci * P(C_i | scene) D_SC(scene)), the scene marginalised over D_SC,
//! - E_PC = alpha_C C_C + alpha_dist C_dist + alpha_SPC C_SPC.

use std::time::Instant;

use crate::features::colour::colour_features;
use crate::features::region::region_features_with_colour;
use crate::features::support::{R2, r2_neighbours};
use crate::features::{SupportContext, support_features, support_features_hidden};
use crate::frame::classes::{ClassList, StructureClass};
use crate::frame::support::SupportType;
use crate::regions::truth::RegionSupporter;

use super::cache::{CachedId, FeatureCache};
use super::confidence::supporter_confidence;
use super::lp::{Fix, Lp, LpStats, Optimality, solve_exact, solve_rounded};
use super::models::Models;
use super::problem::{OptionSupporter, ProblemRegion, SupportOption, SupportProblem};
use super::{Method, SupportConfig};

pub use super::inference::{FrameInference, InferenceInput, RegionInference, support_cycles};

/// Parts of an option's cost kept for the report.
#[derive(Clone, Copy, Debug, Default)]
struct OptionParts {
    e_sp: f64,
    c_dist: f64,
}

fn nlog(p: f64) -> f64 {
    -p.max(1e-12).ln()
}

fn type_index(t: SupportType) -> usize {
    match t {
        SupportType::Below => 0,
        SupportType::Behind => 1,
    }
}

/// The problem of a frame, with per-option cost parts aligned with the problem's options.
struct Built {
    scene_ms: f64,
    problem: SupportProblem,
    parts: Vec<Vec<OptionParts>>,
    scene: Vec<f64>,
    /// Per region: its colour statistics, for the colour attribute.
    colour_features: Vec<[f64; 17]>,
    flags: Vec<String>,
}

/// P_SP for the chosen method: the 35-class prior, or (structure baseline) the prior of the
/// four structure classes, pooled from the same counts.
struct PairPrior<'a> {
    models: &'a Models,
    method: Method,
    structure: Vec<StructureClass>,
    pooled: std::collections::BTreeMap<(StructureClass, Option<StructureClass>, usize), f64>,
    pooled_total: std::collections::BTreeMap<StructureClass, f64>,
    /// -log P_SP of every supported class (rows), supporter class or hidden (the last) and
    /// type, for the 35-class prior: computed once a frame rather than once a pair.
    table: Vec<[f64; 2]>,
    classes: usize,
}

impl<'a> PairPrior<'a> {
    fn new(models: &'a Models, method: Method) -> Self {
        let cl = ClassList::builtin();
        let structure: Vec<StructureClass> = cl.working.iter().map(|c| c.structure).collect();
        let mut pooled = std::collections::BTreeMap::new();
        let mut pooled_total = std::collections::BTreeMap::new();
        // Only the structure baseline reads the pooled counts.
        let rows = if method == Method::Structure {
            models.priors.support.as_slice()
        } else {
            &[]
        };
        for (a, row) in rows.iter().enumerate() {
            for (b, counts) in row.iter().enumerate() {
                let sb = structure.get(b).copied();
                for (t, n) in counts.iter().enumerate() {
                    *pooled.entry((structure[a], sb, t)).or_insert(0.0) += n;
                    *pooled_total.entry(structure[a]).or_insert(0.0) += n;
                }
            }
        }
        let classes = if method == Method::Structure {
            0
        } else {
            models.priors.support.len()
        };
        let priors = &models.priors;
        let table = (0..classes)
            .flat_map(|a| {
                (0..=classes).map(move |j| {
                    let supporter = (j < classes).then(|| j as u16 + 1);
                    [SupportType::Below, SupportType::Behind]
                        .map(|t| nlog(priors.support_given_supported(a as u16 + 1, supporter, t)))
                })
            })
            .collect();
        Self {
            models,
            method,
            structure,
            pooled,
            pooled_total,
            table,
            classes,
        }
    }

    /// -log P_SP(supporter class, type | supported class); supporter None = hidden.
    fn cost(&self, supported: u16, supporter: Option<u16>, t: SupportType) -> f64 {
        if self.method == Method::Structure {
            let s = |c: u16| self.structure.get(usize::from(c).wrapping_sub(1)).copied();
            let (Some(a), b) = (s(supported), supporter.and_then(s)) else {
                return nlog(0.25);
            };
            let n = self
                .pooled
                .get(&(a, b, type_index(t)))
                .copied()
                .unwrap_or(0.0);
            let total = self.pooled_total.get(&a).copied().unwrap_or(0.0);
            // Four structure classes and hidden, two types.
            return nlog((n + 1.0) / (total + 10.0));
        }
        let a = usize::from(supported).wrapping_sub(1);
        let j = supporter.map_or(Some(self.classes), |c| {
            Some(usize::from(c).wrapping_sub(1)).filter(|&j| j < self.classes)
        });
        let cached = j
            .filter(|_| a < self.classes)
            .and_then(|j| self.table.get(a * (self.classes + 1) + j));
        match cached {
            Some(c) => c[type_index(t)],
            // A class outside the priors' (or none): as the prior itself answers it.
            None => nlog(
                self.models
                    .priors
                    .support_given_supported(supported, supporter, t),
            ),
        }
    }
}

/// P_C and the colour statistics of every region, and each region's place in the cache
/// where one is given.
fn region_terms(
    input: &InferenceInput<'_>,
    models: &Models,
    cache: Option<&mut FeatureCache>,
) -> (Vec<Vec<f64>>, Vec<[f64; 17]>, Vec<CachedId>) {
    let Some(cache) = cache else {
        let (probs, colour) = input
            .regions
            .iter()
            .map(|r| {
                models.classes.region_probabilities_and_colour(
                    input.frame,
                    input.analysis,
                    r,
                    input.classes,
                )
            })
            .unzip();
        return (probs, colour, Vec::new());
    };
    cache.use_frame(&input.frame.source.name, input.frame.source.index);
    let ids: Vec<CachedId> = input
        .regions
        .iter()
        .map(|r| {
            cache.region(r, || {
                let colour = colour_features(input.frame, &r.pixels);
                let features = region_features_with_colour(
                    input.frame,
                    &input.analysis.normals,
                    &input.analysis.alignment,
                    &input.analysis.room,
                    r,
                    &colour,
                );
                (features, colour)
            })
        })
        .collect();
    let (probs, colour) = input
        .regions
        .iter()
        .zip(&ids)
        .map(|(r, &id)| {
            let (features, colour) = cache.features(id);
            (
                models.classes.probabilities_of(r, features, input.classes),
                *colour,
            )
        })
        .unzip();
    (probs, colour, ids)
}

fn build_problem(
    input: &InferenceInput<'_>,
    models: &Models,
    cfg: &SupportConfig,
    method: Method,
    mut cache: Option<&mut FeatureCache>,
) -> Built {
    let cl = ClassList::builtin();
    let floor_class = cl.working_id("floor").unwrap_or(1);
    let mut flags = Vec::new();
    let regions = input.regions;
    let (region_probs, colour_features, cached_ids) =
        region_terms(input, models, cache.as_deref_mut());
    let t_scene = Instant::now();
    let scene = match input.scene {
        Some(s) => s.to_vec(),
        None => models
            .scenes
            .probabilities(input.frame, input.analysis, &region_probs),
    };
    let scene_ms = t_scene.elapsed().as_secs_f64() * 1000.0;
    let prior = PairPrior::new(models, method);
    // Candidate classes with E_C.
    let lowest = regions
        .iter()
        .map(|r| r.bottom)
        .filter(|b| b.is_finite())
        .fold(f64::INFINITY, f64::min);
    let classes: Vec<Vec<(u16, f64)>> = regions
        .iter()
        .zip(&region_probs)
        .map(|(r, probs)| {
            let mut ranked: Vec<(u16, f64)> = probs
                .iter()
                .enumerate()
                .filter(|(_, p)| **p > 1e-6)
                .map(|(k, p)| (k as u16 + 1, *p))
                .collect();
            ranked.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
            let can_be_floor = !r.bottom.is_finite() || r.bottom <= lowest + cfg.floor_tolerance;
            let mut kept: Vec<(u16, f64)> = ranked
                .iter()
                .copied()
                .filter(|(c, _)| *c != floor_class || can_be_floor)
                .take(cfg.top_classes.max(1))
                .collect();
            if kept.is_empty() {
                // Only the floor class, but not the lowest region: keep it, and say so.
                kept = ranked.into_iter().take(1).collect();
            }
            kept.into_iter()
                .map(|(c, p)| {
                    let scene_prior: f64 = if method == Method::Structure {
                        1.0
                    } else {
                        scene
                            .iter()
                            .enumerate()
                            .map(|(s, d)| d * models.priors.class_given_scene(c, s))
                            .sum()
                    };
                    (c, nlog(p) + nlog(scene_prior))
                })
                .collect()
        })
        .collect();
    let ctx = SupportContext::new(regions, input.analysis.camera());
    let mut problem_regions = Vec::with_capacity(regions.len());
    let mut parts = Vec::with_capacity(regions.len());
    for (i, r) in regions.iter().enumerate() {
        let mut options: Vec<(SupportOption, OptionParts, f64)> = Vec::new();
        let has_floor = classes[i].iter().any(|(c, _)| *c == floor_class);
        if has_floor {
            if r.bottom.is_finite() && r.bottom > lowest + cfg.floor_tolerance {
                flags.push(format!(
                    "region {i}: classed floor but {:.2} m above the lowest region",
                    r.bottom - lowest
                ));
            }
            options.push((
                SupportOption {
                    supporter: OptionSupporter::Floor,
                    cost: 0.0,
                    pair_cost: Vec::new(),
                },
                OptionParts::default(),
                f64::NEG_INFINITY,
            ));
        }
        let hidden_p = models.support.probabilities(&support_features_hidden(r));
        for t in [SupportType::Below, SupportType::Behind] {
            let e_sp = nlog(hidden_p[type_index(t)]);
            let pair_cost = classes[i]
                .iter()
                .map(|(c, _)| vec![cfg.alpha_class * prior.cost(*c, None, t)])
                .collect();
            options.push((
                SupportOption {
                    supporter: OptionSupporter::Hidden { support_type: t },
                    cost: e_sp + cfg.alpha_spc * cfg.k_hidden,
                    pair_cost,
                },
                OptionParts { e_sp, c_dist: 0.0 },
                f64::NEG_INFINITY,
            ));
        }
        let mut region_options = Vec::new();
        for (j, s) in regions.iter().enumerate() {
            if i == j
                || (s.bottom.is_finite()
                    && r.top.is_finite()
                    && s.bottom > r.top + cfg.height_tolerance)
            {
                continue;
            }
            let f = match (cache.as_deref_mut(), cached_ids.get(i), cached_ids.get(j)) {
                (Some(c), Some(&a), Some(&b)) => {
                    let mut f = c.pair(a, b, || support_features(&ctx, r, s));
                    f[R2] = r2_neighbours(r, s);
                    f
                }
                _ => support_features(&ctx, r, s),
            };
            let p = models.support.probabilities(&f);
            for t in [SupportType::Below, SupportType::Behind] {
                let e_sp = nlog(p[type_index(t)]);
                // The paper's equation pairs the squared vertical gap with its "behind" code and
                // the horizontal distance with "below"; the physically sensible pairing is the
                // other way round, used here: from below, the gap between the supported
                // region's bottom and the supporter's top; from behind, how far apart they are
                // across the floor.
                let c_dist = match t {
                    SupportType::Below => {
                        let g = r.bottom - s.top;
                        if g.is_finite() { g * g } else { 0.0 }
                    }
                    // G1's horizontal distance, NaN where a hull is empty.
                    SupportType::Behind => {
                        if f[1].is_finite() {
                            f[1]
                        } else {
                            0.0
                        }
                    }
                };
                let pair_cost: Vec<Vec<f64>> = classes[i]
                    .iter()
                    .map(|(ci, _)| {
                        classes[j]
                            .iter()
                            .map(|(cj, _)| {
                                if *cj == floor_class && t == SupportType::Behind {
                                    f64::INFINITY
                                } else {
                                    cfg.alpha_class * prior.cost(*ci, Some(*cj), t)
                                }
                            })
                            .collect()
                    })
                    .collect();
                let cheapest_pair = pair_cost
                    .iter()
                    .flatten()
                    .copied()
                    .fold(f64::INFINITY, f64::min);
                if !cheapest_pair.is_finite() {
                    continue;
                }
                let cost = e_sp + cfg.alpha_dist * c_dist;
                region_options.push((
                    SupportOption {
                        supporter: OptionSupporter::Region {
                            region: j,
                            support_type: t,
                        },
                        cost,
                        pair_cost,
                    },
                    OptionParts { e_sp, c_dist },
                    cost + cheapest_pair,
                ));
            }
        }
        region_options.sort_by(|a, b| a.2.total_cmp(&b.2));
        region_options.truncate(cfg.max_supporters);
        options.extend(region_options);
        let (opts, p): (Vec<SupportOption>, Vec<OptionParts>) =
            options.into_iter().map(|(o, p, _)| (o, p)).unzip();
        problem_regions.push(ProblemRegion {
            classes: classes[i].clone(),
            options: opts,
        });
        parts.push(p);
    }
    if !regions.is_empty() && !classes.iter().flatten().any(|(c, _)| *c == floor_class) {
        flags.push(
            "no region can be the floor: every region is supported by another or hidden".into(),
        );
    }
    Built {
        scene_ms,
        problem: SupportProblem {
            regions: problem_regions,
            floor_class,
        },
        parts,
        scene,
        colour_features,
        flags,
    }
}

/// Infers supporters, types and classes for the regions of a frame.
#[must_use]
pub fn infer(
    input: &InferenceInput<'_>,
    models: &Models,
    cfg: &SupportConfig,
    method: Method,
) -> FrameInference {
    infer_with(input, models, cfg, method, &[])
}

/// A region's supporter held fixed during inference (an annotator's edit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeldSupport {
    pub region: usize,
    pub supporter: RegionSupporter,
}

/// [`infer`] with some supporters held fixed: they become constraints of the LP.
#[must_use]
pub fn infer_with(
    input: &InferenceInput<'_>,
    models: &Models,
    cfg: &SupportConfig,
    method: Method,
    held: &[HeldSupport],
) -> FrameInference {
    infer_cached(input, models, cfg, method, held, None)
}

/// [`infer_with`] keeping the regions' features in `cache` (or taking them from it), so that
/// inference again after an edit that keeps the regions skips the features.
#[must_use]
pub fn infer_cached(
    input: &InferenceInput<'_>,
    models: &Models,
    cfg: &SupportConfig,
    method: Method,
    held: &[HeldSupport],
    cache: Option<&mut FeatureCache>,
) -> FrameInference {
    let t = Instant::now();
    if method == Method::Nearest {
        return super::baselines::nearest_surface(input, models);
    }
    let built = build_problem(input, models, cfg, method, cache);
    let build_ms = t.elapsed().as_secs_f64() * 1000.0;
    let scene_ms = built.scene_ms;
    let mut flags = built.flags.clone();
    let cl = ClassList::builtin();
    let scene_type = crate::learn::logistic::argmax(&built.scene);
    let mut out = FrameInference {
        frame: input.frame.source.name.clone(),
        index: input.frame.source.index,
        method,
        classes: input.classes,
        scene_type,
        scene_probabilities: built.scene.clone(),
        regions: Vec::new(),
        energy: 0.0,
        lp_bound: 0.0,
        optimality: Optimality::Integral,
        lp: LpStats::default(),
        solves: 0,
        build_ms,
        scene_ms,
        solve_ms: 0.0,
        flags: Vec::new(),
    };
    if input.regions.is_empty() {
        flags.push("no regions".into());
        out.flags = flags;
        return out;
    }
    let t = Instant::now();
    let lp = Lp::new(&built.problem);
    let mut fixes = Vec::new();
    for h in held {
        let Some(r) = built.problem.regions.get(h.region) else {
            continue;
        };
        let want = match h.supporter {
            RegionSupporter::Floor => Some(OptionSupporter::Floor),
            RegionSupporter::Hidden { support_type } => {
                Some(OptionSupporter::Hidden { support_type })
            }
            RegionSupporter::Region {
                region,
                support_type,
            } => Some(OptionSupporter::Region {
                region,
                support_type,
            }),
            RegionSupporter::Unknown => None,
        };
        match want.and_then(|w| r.options.iter().position(|o| o.supporter == w)) {
            Some(o) => fixes.push(Fix {
                var: lp.b_sp(h.region, o),
                value: 1.0,
            }),
            None => flags.push(format!(
                "region {}: the held supporter is not a possible option; ignored",
                h.region
            )),
        }
    }
    let solved = if cfg.exact {
        solve_exact(&built.problem, &lp, &fixes)
    } else {
        solve_rounded(&built.problem, &lp, &fixes)
    };
    out.solve_ms = t.elapsed().as_secs_f64() * 1000.0;
    let assignment = match solved {
        Ok(s) => {
            out.energy = s.energy;
            out.lp_bound = s.lp_bound;
            out.optimality = s.optimality;
            out.lp = s.stats;
            out.solves = s.solves;
            s.assignment
        }
        Err(e) => {
            // A defined answer: every region on a hidden supporter from below, in its most
            // probable class, flagged.
            flags.push(format!(
                "LP failed ({e}): every region set to a hidden supporter"
            ));
            out.optimality = Optimality::Failed;
            built
                .problem
                .regions
                .iter()
                .map(|r| {
                    let o = r
                        .options
                        .iter()
                        .position(|o| {
                            matches!(
                                o.supporter,
                                OptionSupporter::Hidden {
                                    support_type: SupportType::Below
                                }
                            )
                        })
                        .unwrap_or(0);
                    (o, 0)
                })
                .collect()
        }
    };
    let confidence = supporter_confidence(&built.problem, &assignment);
    for (i, &(o, c)) in assignment.iter().enumerate() {
        let pr = &built.problem.regions[i];
        let opt = &pr.options[o];
        let parts = built.parts[i][o];
        let (class, e_c) = pr.classes[c];
        let (supporter, pair) = match opt.supporter {
            OptionSupporter::Floor => (RegionSupporter::Floor, 0.0),
            OptionSupporter::Hidden { support_type } => (
                RegionSupporter::Hidden { support_type },
                opt.pair_cost
                    .get(c)
                    .and_then(|r| r.first())
                    .copied()
                    .unwrap_or(0.0),
            ),
            OptionSupporter::Region {
                region,
                support_type,
            } => (
                RegionSupporter::Region {
                    region,
                    support_type,
                },
                opt.pair_cost
                    .get(c)
                    .and_then(|r| r.get(assignment[region].1))
                    .copied()
                    .unwrap_or(0.0),
            ),
        };
        let (colour, colour_probability) =
            models.colours.classify_features(&built.colour_features[i]);
        out.regions.push(RegionInference {
            region: i,
            class,
            class_name: cl.working_name(class).to_owned(),
            supporter,
            e_sp: parts.e_sp,
            e_c,
            c_class_pair: pair,
            c_dist: parts.c_dist,
            hidden: matches!(opt.supporter, OptionSupporter::Hidden { .. }),
            colour: cl.colours.get(colour).cloned().unwrap_or_default(),
            colour_probability,
            confidence: confidence.get(i).copied().flatten(),
        });
    }
    flags.extend(support_cycles(&out.regions));
    out.flags = flags;
    out
}

/// The support problem the energy makes of a frame (for benchmarks and tools that solve it
/// themselves).
#[must_use]
pub fn support_problem(
    input: &InferenceInput<'_>,
    models: &Models,
    cfg: &SupportConfig,
    method: Method,
) -> SupportProblem {
    build_problem(input, models, cfg, method, None).problem
}

#[cfg(test)]
mod tests {
    use super::*;

    fn region(id: usize, supporter: RegionSupporter) -> RegionInference {
        RegionInference {
            region: id,
            class: 0,
            class_name: format!("r{id}"),
            supporter,
            e_sp: 0.0,
            e_c: 0.0,
            c_class_pair: 0.0,
            c_dist: 0.0,
            hidden: false,
            colour: String::new(),
            colour_probability: 0.0,
            confidence: None,
        }
    }

    fn on(r: usize) -> RegionSupporter {
        RegionSupporter::Region {
            region: r,
            support_type: SupportType::Below,
        }
    }

    /// Two regions on each other, and a three-cycle beside a chain into it: one flag for
    /// each cycle, naming its regions in order, none for the chain or for a tree.
    #[test]
    fn each_support_cycle_is_flagged_once() {
        let tree = [
            region(0, RegionSupporter::Floor),
            region(1, on(0)),
            region(2, on(1)),
        ];
        assert!(support_cycles(&tree).is_empty());
        let cycles = [
            region(0, RegionSupporter::Floor),
            region(1, on(2)),
            region(2, on(1)),
            region(3, on(4)),
            region(4, on(5)),
            region(5, on(3)),
            region(6, on(3)),
        ];
        let flags = support_cycles(&cycles);
        assert_eq!(flags.len(), 2, "{flags:?}");
        assert!(
            flags[0].contains("region 1 (r1) -> region 2 (r2) -> region 1 (r1)"),
            "{flags:?}"
        );
        assert!(
            flags[1].contains("region 3 (r3) -> region 4 (r4) -> region 5 (r5) -> region 3 (r3)"),
            "{flags:?}"
        );
    }
}
