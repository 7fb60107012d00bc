//! The verdicts on a family of claims "X is better than Y", each read from the score
//! interval of P(X better than Y) ([`probability_of_improvement_interval`]) on the per-run
//! order ([`RunResult::score`](super::scoring::RunResult::score)), in four words:
//!
//! - **better** (or **worse**): the two-sided test of P = 1/2 rejects at the family's level
//!   after Holm's step-down correction over the family, and the estimate is above (below)
//!   1/2;
//! - **equivalent**: otherwise, the two one-sided tests of P <= low and P >= high (the
//!   equivalence margin, [0.40, 0.60] by default) both reject after Holm's correction: the
//!   whole interval at level 1 - 2 alpha lies inside the margin;
//! - **inconclusive**: neither; [`Judgement::runs_needed`] says how many runs per method
//!   would resolve it if the estimate stayed where it is;
//! - **no data**: a method of the comparison has no runs.
//!
//! A p-value here is the level at which the score interval's end reaches the null value: the
//! smallest alpha whose (1 - alpha) interval excludes 1/2 (for the equivalence, whose
//! (1 - 2 alpha) interval lies inside the margin), found by bisection; the intervals are
//! nested in their level, so it is well defined. Holm's correction multiplies the i-th
//! smallest of the family's m p-values by m - i + 1 and makes the products non-decreasing;
//! it controls the family-wise error at alpha for any dependence between the claims. The
//! interval shown beside a verdict is the simultaneous one, at level 1 - alpha / m
//! (Bonferroni): where it excludes 1/2, Holm rejects too.
//!
//! ```
//! use bench_tasks::experiments::verdict::{Comparison, Verdict, VerdictRule, judge};
//! use bench_tasks::statistics::Pairing;
//!
//! let strong: Vec<f64> = (0..20).map(|i| 100.0 + i as f64).collect();
//! let weak: Vec<f64> = (0..20).map(|i| i as f64).collect();
//! let family = [Some(Comparison { x: &strong, y: &weak, pairing: Pairing::Paired }), None];
//! let judged = judge(&family, &VerdictRule::default())?;
//! assert_eq!(judged[0].as_ref().unwrap().verdict, Verdict::Better);
//! assert!(judged[1].is_none());
//! # Ok::<(), bench_tasks::statistics::StatisticsError>(())
//! ```

use crate::statistics::{Interval, Pairing, StatisticsError, probability_of_improvement_interval};

/// The family-wise error rate of the verdicts.
pub const FAMILY_ALPHA: f64 = 0.05;
/// The equivalence margin of P(X better than Y): a P inside it is a difference too small to
/// matter (one method better in at most 60 of 100 random pairings of runs).
pub const EQUIVALENCE_MARGIN: (f64, f64) = (0.40, 0.60);

/// How a family of comparisons is judged.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct VerdictRule {
    /// The family-wise error rate alpha, in (0, 1/2).
    pub alpha: f64,
    /// The low end of the equivalence margin, in (0, 1/2).
    pub margin_low: f64,
    /// The high end, in (1/2, 1).
    pub margin_high: f64,
}

impl Default for VerdictRule {
    /// [`FAMILY_ALPHA`] and [`EQUIVALENCE_MARGIN`].
    fn default() -> VerdictRule {
        VerdictRule {
            alpha: FAMILY_ALPHA,
            margin_low: EQUIVALENCE_MARGIN.0,
            margin_high: EQUIVALENCE_MARGIN.1,
        }
    }
}

impl VerdictRule {
    /// Checks the ranges: alpha in (0, 1/2), the margin around 1/2 inside (0, 1).
    pub fn validate(&self) -> Result<(), StatisticsError> {
        let ok = self.alpha > 0.0
            && self.alpha < 0.5
            && self.margin_low > 0.0
            && self.margin_low < 0.5
            && self.margin_high > 0.5
            && self.margin_high < 1.0;
        if ok {
            Ok(())
        } else {
            Err(StatisticsError::InvalidVerdictRule {
                alpha: self.alpha,
                low: self.margin_low,
                high: self.margin_high,
            })
        }
    }
}

/// A claim's verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum Verdict {
    /// X is better than Y: P(X better than Y) > 1/2 at the family's level.
    Better,
    /// X is worse than Y: P < 1/2 at the family's level.
    Worse,
    /// No difference that matters: P inside the equivalence margin at the family's level.
    Equivalent,
    /// Too few runs to tell.
    Inconclusive,
    /// A method has no runs.
    NoData,
}

impl Verdict {
    /// In words.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Better => "better",
            Verdict::Worse => "worse",
            Verdict::Equivalent => "equivalent",
            Verdict::Inconclusive => "inconclusive",
            Verdict::NoData => "no data",
        }
    }
}

/// One comparison of a family: the per-run scores of X and of Y (larger is better) and
/// whether run i of each shares its seed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Comparison<'a> {
    /// The scores of X's runs.
    pub x: &'a [f64],
    /// The scores of Y's runs.
    pub y: &'a [f64],
    /// How the runs are related ([`Pairing::Paired`] needs equal lengths).
    pub pairing: Pairing,
}

/// What the family's rule says of one comparison.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Judgement {
    /// The score interval of P(X better than Y) at level 1 - alpha, uncorrected.
    pub interval: Interval,
    /// The simultaneous interval, at level 1 - alpha / m for a family of m comparisons.
    pub simultaneous: Interval,
    /// The p-value of P = 1/2 (two-sided).
    pub p_difference: f64,
    /// The same after Holm's correction over the family.
    pub p_difference_holm: f64,
    /// The p-value of the equivalence (the larger of the two one-sided tests of the margin;
    /// 1 where the estimate lies outside it).
    pub p_equivalence: f64,
    /// The same after Holm's correction over the family.
    pub p_equivalence_holm: f64,
    /// The verdict.
    pub verdict: Verdict,
    /// For an inconclusive verdict: the runs per method at which the interval would be
    /// narrow enough to decide (exclude 1/2, or lie inside the margin, whichever needs fewer
    /// runs), if the estimate stayed where it is and the width shrank as one over the root
    /// of the runs. `None` for the other verdicts.
    pub runs_needed: Option<usize>,
    /// The comparisons in the family (m).
    pub family: usize,
    /// Whether the runs were paired.
    #[cfg_attr(feature = "serde", serde(serialize_with = "pairing_name"))]
    pub pairing: Pairing,
}

#[cfg(feature = "serde")]
fn pairing_name<S: serde::Serializer>(p: &Pairing, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(match p {
        Pairing::Paired => "paired",
        Pairing::Independent => "independent",
    })
}

/// Judges a family of comparisons; `None` entries (a method without runs) are not counted in
/// the family and come back `None`. Errors: a bad rule ([`VerdictRule::validate`]) or bad
/// samples (those of [`probability_of_improvement_interval`]).
pub fn judge(
    family: &[Option<Comparison<'_>>],
    rule: &VerdictRule,
) -> Result<Vec<Option<Judgement>>, StatisticsError> {
    rule.validate()?;
    let m = family.iter().flatten().count();
    let mut intervals = Vec::with_capacity(m);
    let mut p_difference = Vec::with_capacity(m);
    let mut p_equivalence = Vec::with_capacity(m);
    for c in family.iter().flatten() {
        let interval =
            |confidence| probability_of_improvement_interval(c.x, c.y, c.pairing, confidence);
        // Errors surface once, here, and not inside the searches.
        intervals.push(interval(1.0 - rule.alpha)?);
        p_difference.push(smallest_level(
            |a| interval(1.0 - a).is_ok_and(|i| i.low > 0.5 || i.high < 0.5),
            1.0,
        ));
        p_equivalence.push(smallest_level(
            |a| {
                interval(1.0 - 2.0 * a)
                    .is_ok_and(|i| i.low > rule.margin_low && i.high < rule.margin_high)
            },
            0.5,
        ));
    }
    let holm_difference = holm(&p_difference);
    let holm_equivalence = holm(&p_equivalence);
    let mut k = 0;
    family
        .iter()
        .map(|c| {
            let Some(c) = c else { return Ok(None) };
            let interval = intervals[k];
            let simultaneous = probability_of_improvement_interval(
                c.x,
                c.y,
                c.pairing,
                1.0 - rule.alpha / m as f64,
            )?;
            let verdict = if holm_difference[k] <= rule.alpha && interval.estimate != 0.5 {
                if interval.estimate > 0.5 {
                    Verdict::Better
                } else {
                    Verdict::Worse
                }
            } else if holm_equivalence[k] <= rule.alpha {
                Verdict::Equivalent
            } else {
                Verdict::Inconclusive
            };
            let runs_needed = if verdict == Verdict::Inconclusive {
                let equivalence_interval = probability_of_improvement_interval(
                    c.x,
                    c.y,
                    c.pairing,
                    1.0 - 2.0 * rule.alpha / m as f64,
                )?;
                Some(runs_to_resolve(
                    0.5 * (c.x.len() + c.y.len()) as f64,
                    interval.estimate,
                    &simultaneous,
                    &equivalence_interval,
                    rule,
                ))
            } else {
                None
            };
            let judgement = Judgement {
                interval,
                simultaneous,
                p_difference: p_difference[k],
                p_difference_holm: holm_difference[k],
                p_equivalence: p_equivalence[k],
                p_equivalence_holm: holm_equivalence[k],
                verdict,
                runs_needed,
                family: m,
                pairing: c.pairing,
            };
            k += 1;
            Ok(Some(judgement))
        })
        .collect()
}

/// The smallest level a in (0, `top`) at which `rejects(a)` holds, for a `rejects` that is
/// false below some level and true above it (nested intervals); `top` (a p-value of 1 for
/// the difference, of 1 for the equivalence) where it holds nowhere below `top`. Bisection to
/// 1e-9.
fn smallest_level(rejects: impl Fn(f64) -> bool, top: f64) -> f64 {
    let almost_top = top * (1.0 - 1e-12);
    if !rejects(almost_top) {
        return 1.0;
    }
    let (mut low, mut high) = (0.0, almost_top);
    if rejects(1e-300) {
        return 0.0;
    }
    while high - low > 1e-9 {
        let middle = 0.5 * (low + high);
        if rejects(middle) {
            high = middle;
        } else {
            low = middle;
        }
    }
    // The equivalence's level is alpha of one of two one-sided tests; the p-value of the
    // pair is that alpha.
    high
}

/// Holm's step-down adjustment of `p`: the i-th smallest (from 1) times m - i + 1, made
/// non-decreasing in that order and capped at 1, returned in the given order.
pub fn holm(p: &[f64]) -> Vec<f64> {
    let m = p.len();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| p[a].total_cmp(&p[b]));
    let mut adjusted = vec![0.0; m];
    let mut running: f64 = 0.0;
    for (i, &index) in order.iter().enumerate() {
        running = running.max(((m - i) as f64 * p[index]).min(1.0));
        adjusted[index] = running;
    }
    adjusted
}

/// The runs per method (now `runs`) at which an interval of P shrinking as one over the root
/// of the runs would decide: exclude 1/2 at the simultaneous level, or lie inside the margin
/// at its level; the fewer of the two.
fn runs_to_resolve(
    runs: f64,
    estimate: f64,
    simultaneous: &Interval,
    equivalence: &Interval,
    rule: &VerdictRule,
) -> usize {
    let needed = |half_width: f64, room: f64| {
        (room > 0.0).then(|| (runs * (half_width / room).powi(2)).ceil())
    };
    let difference = needed(
        0.5 * (simultaneous.high - simultaneous.low),
        (estimate - 0.5).abs(),
    );
    let equivalent = needed(
        0.5 * (equivalence.high - equivalence.low),
        (estimate - rule.margin_low).min(rule.margin_high - estimate),
    );
    let best = match (difference, equivalent) {
        (Some(a), Some(b)) => a.min(b),
        (Some(a), None) | (None, Some(a)) => a,
        // Unreachable: an estimate of 1/2 lies inside the margin.
        (None, None) => f64::INFINITY,
    };
    // At least one more run than now: the verdict was not reached at `runs`.
    if best.is_finite() {
        (best as usize).max(runs.ceil() as usize + 1)
    } else {
        usize::MAX
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holm_multiplies_by_the_remaining_hypotheses_and_stays_monotone() {
        // By hand: sorted 0.01, 0.02, 0.04 times 3, 2, 1: 0.03, 0.04, 0.04.
        let a = holm(&[0.04, 0.01, 0.02]);
        let expect = [0.04, 0.03, 0.04];
        for (x, e) in a.iter().zip(expect) {
            assert!((x - e).abs() < 1e-15, "{a:?}");
        }
        // Capped at 1, and a single hypothesis is unchanged.
        assert_eq!(holm(&[0.6, 0.7]), vec![1.0, 1.0]);
        assert_eq!(holm(&[0.3]), vec![0.3]);
        assert!(holm(&[]).is_empty());
    }

    fn scores(values: impl IntoIterator<Item = i32>) -> Vec<f64> {
        values.into_iter().map(f64::from).collect()
    }

    #[test]
    fn the_difference_p_value_is_where_the_interval_touches_one_half() {
        let x = scores([5, 7, 8, 9, 11, 12, 13, 15, 16, 18]);
        let y = scores([1, 2, 4, 6, 7, 9, 10, 10, 12, 14]);
        let rule = VerdictRule::default();
        let j = judge(
            &[Some(Comparison {
                x: &x,
                y: &y,
                pairing: Pairing::Independent,
            })],
            &rule,
        )
        .unwrap()[0]
            .unwrap();
        // The interval at 1 - p just touches 1/2: slightly narrower excludes it, wider not.
        let at = |c| probability_of_improvement_interval(&x, &y, Pairing::Independent, c).unwrap();
        assert!(at(1.0 - j.p_difference * 1.001).low > 0.5);
        assert!(at(1.0 - j.p_difference * 0.999).low <= 0.5);
        // A family of one: Holm and Bonferroni change nothing.
        assert_eq!(j.p_difference_holm, j.p_difference);
        assert_eq!(j.simultaneous, j.interval);
    }

    #[test]
    fn four_words_from_four_families() {
        let rule = VerdictRule::default();
        let up = scores(100..140);
        let down = scores(0..40);
        // Identical runs on both sides, 400 of them: P = 1/2 exactly, narrowly.
        let same: Vec<f64> = (0..400).map(|i| f64::from(i % 20)).collect();
        let few_a = scores([3, 5, 9]);
        let few_b = scores([2, 6, 8]);
        let family = [
            Some(Comparison {
                x: &up,
                y: &down,
                pairing: Pairing::Paired,
            }),
            Some(Comparison {
                x: &down,
                y: &up,
                pairing: Pairing::Paired,
            }),
            Some(Comparison {
                x: &same,
                y: &same,
                pairing: Pairing::Independent,
            }),
            Some(Comparison {
                x: &few_a,
                y: &few_b,
                pairing: Pairing::Independent,
            }),
            None,
        ];
        let j = judge(&family, &rule).unwrap();
        let verdicts: Vec<Option<Verdict>> = j.iter().map(|j| j.map(|j| j.verdict)).collect();
        assert_eq!(
            verdicts,
            vec![
                Some(Verdict::Better),
                Some(Verdict::Worse),
                Some(Verdict::Equivalent),
                Some(Verdict::Inconclusive),
                None
            ]
        );
        assert!(j.iter().flatten().all(|j| j.family == 4));
        // Only the inconclusive one states the runs it needs, more than it has.
        let needed: Vec<Option<usize>> = j.iter().flatten().map(|j| j.runs_needed).collect();
        assert_eq!(needed[..3], [None, None, None]);
        assert!(needed[3].unwrap() > 3);
        // The simultaneous interval (level 1 - 0.05 / 4) holds the 95 % one.
        for j in j.iter().flatten() {
            assert!(j.simultaneous.low <= j.interval.low && j.simultaneous.high >= j.interval.high);
        }
    }

    #[test]
    fn holm_can_turn_a_lone_verdict_into_an_inconclusive_one() {
        // A difference that a single test declares (p just below 0.05) fails when two other
        // claims with large p-values join the family (Holm multiplies the smallest by 3).
        let rule = VerdictRule::default();
        let y = scores(0..20);
        let mut shift = 0.0;
        let (x, p) = loop {
            let x: Vec<f64> = (0..20).map(|i| f64::from(i) + shift).collect();
            let j = judge(
                &[Some(Comparison {
                    x: &x,
                    y: &y,
                    pairing: Pairing::Independent,
                })],
                &rule,
            )
            .unwrap()[0]
                .unwrap();
            if j.verdict == Verdict::Better {
                break (x, j.p_difference);
            }
            shift += 0.5;
        };
        assert!(p <= 0.05 && p > 0.05 / 3.0, "p = {p} at shift {shift}");
        let flat = scores(0..20);
        let family = [
            Some(Comparison {
                x: &x,
                y: &y,
                pairing: Pairing::Independent,
            }),
            Some(Comparison {
                x: &flat,
                y: &flat,
                pairing: Pairing::Independent,
            }),
            Some(Comparison {
                x: &flat,
                y: &flat,
                pairing: Pairing::Independent,
            }),
        ];
        let j = judge(&family, &rule).unwrap();
        assert_eq!(j[0].unwrap().verdict, Verdict::Inconclusive);
        assert!((j[0].unwrap().p_difference_holm - 3.0 * p).abs() < 1e-6);
    }

    #[test]
    fn bad_rules_and_samples_are_refused() {
        let x = scores([1, 2]);
        for rule in [
            VerdictRule {
                alpha: 0.0,
                ..VerdictRule::default()
            },
            VerdictRule {
                alpha: f64::NAN,
                ..VerdictRule::default()
            },
            VerdictRule {
                margin_low: 0.5,
                ..VerdictRule::default()
            },
            VerdictRule {
                margin_high: 1.0,
                ..VerdictRule::default()
            },
        ] {
            assert!(matches!(
                judge(&[], &rule),
                Err(StatisticsError::InvalidVerdictRule { .. })
            ));
        }
        let nan = [f64::NAN, 1.0];
        assert!(
            judge(
                &[Some(Comparison {
                    x: &x,
                    y: &nan,
                    pairing: Pairing::Independent
                })],
                &VerdictRule::default()
            )
            .is_err()
        );
        assert!(
            judge(
                &[Some(Comparison {
                    x: &x,
                    y: &x[..1],
                    pairing: Pairing::Paired
                })],
                &VerdictRule::default()
            )
            .is_err()
        );
    }
}
