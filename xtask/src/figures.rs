//! The paper's figures from the finished runs: learning curves like figures 5-7.

use std::path::Path;

use anyhow::Result;

use bench_tasks::experiments::{FigureRun, PolicyForm};

use crate::experiments::ExperimentPlan;
use crate::plots::{PALETTE, Panel, Series, draw_panels};
use crate::store::{RunRecord, average_reward, episodes_since_contact, leaf_theta, load_runs};

/// Picks the run a figure shows: the best (earliest first pass) or a typical one (the median
/// first pass among runs with a pass; without any pass, the median final reward).
pub fn pick_run(runs: &[RunRecord], which: FigureRun) -> Option<&RunRecord> {
    let mut with_pass: Vec<&RunRecord> = runs
        .iter()
        .filter(|r| r.outcome.first_pass.is_some())
        .collect();
    with_pass.sort_by_key(|r| (r.outcome.first_pass, r.run));
    if !with_pass.is_empty() {
        return Some(match which {
            FigureRun::Best => with_pass[0],
            FigureRun::Typical => with_pass[(with_pass.len() - 1) / 2],
        });
    }
    let mut all: Vec<&RunRecord> = runs.iter().collect();
    let final_reward = |r: &RunRecord| {
        r.outcome
            .episodes
            .last()
            .map_or(f64::NEG_INFINITY, average_reward)
    };
    all.sort_by(|a, b| final_reward(b).total_cmp(&final_reward(a)));
    match which {
        FigureRun::Best => all.first().copied(),
        FigureRun::Typical => all.get(all.len().saturating_sub(1) / 2).copied(),
    }
}

fn reward_series(runs: &[RunRecord], chosen: &RunRecord, color: usize) -> Vec<Series> {
    let mut out: Vec<Series> = runs
        .iter()
        .filter(|r| r.run != chosen.run)
        .map(|r| Series {
            label: String::new(),
            points: r
                .outcome
                .episodes
                .iter()
                .map(|e| (e.episode as f64, average_reward(e)))
                .collect(),
            color: PALETTE[7],
            markers: vec![],
            thin: true,
        })
        .collect();
    out.push(Series {
        label: format!("run {} (circles: passes)", chosen.run),
        points: chosen
            .outcome
            .episodes
            .iter()
            .map(|e| (e.episode as f64, average_reward(e)))
            .collect(),
        color: PALETTE[color],
        markers: chosen
            .outcome
            .episodes
            .iter()
            .filter(|e| e.successes > 0)
            .map(|e| (e.episode as f64, average_reward(e)))
            .collect(),
        thin: false,
    });
    out
}

/// Series of theta_i (or, with `leaf`, of the tree's leaf coefficients Theta_i) over episodes.
fn parameter_series(
    chosen: &RunRecord,
    policy: PolicyForm,
    range: std::ops::Range<usize>,
    leaf: bool,
) -> Vec<Series> {
    let leaves: Vec<Vec<f64>> = if leaf {
        chosen
            .outcome
            .episodes
            .iter()
            .map(|e| leaf_theta(policy, &e.theta))
            .collect()
    } else {
        Vec::new()
    };
    range
        .clone()
        .map(|i| Series {
            label: if range.len() <= 8 {
                format!("theta_{}", i - range.start + 1)
            } else {
                String::new()
            },
            points: chosen
                .outcome
                .episodes
                .iter()
                .enumerate()
                .map(|(k, e)| {
                    let v = if leaf {
                        leaves[k].get(i)
                    } else {
                        e.theta.get(i)
                    };
                    (e.episode as f64, v.copied().unwrap_or(f64::NAN))
                })
                .collect(),
            color: PALETTE[(i - range.start) % PALETTE.len()],
            markers: vec![],
            thin: false,
        })
        .collect()
}

fn since_contact_series(chosen: &RunRecord, color: usize) -> Vec<Series> {
    let episodes = &chosen.outcome.episodes;
    let points: Vec<(f64, f64)> = episodes
        .iter()
        .zip(episodes_since_contact(episodes))
        .map(|(e, since)| (e.episode as f64, since as f64))
        .collect();
    vec![Series {
        label: String::new(),
        markers: episodes
            .iter()
            .zip(&points)
            .filter(|(e, _)| e.successes > 0)
            .map(|(_, p)| *p)
            .collect(),
        points,
        color: PALETTE[color],
        thin: false,
    }]
}

/// Writes one learning-curve figure per method of `plan` into `<out>/<experiment>/`.
pub fn learning_curves(out: &Path, plan: &ExperimentPlan) -> Result<()> {
    for (k, m) in plan.methods.iter().enumerate() {
        let runs = load_runs(out, plan.name, &m.name)?;
        let Some(chosen) = pick_run(&runs, m.figure_run) else {
            continue;
        };
        let which = match m.figure_run {
            FigureRun::Best => "best run",
            FigureRun::Typical => "typical run",
        };
        let mut panels = vec![Panel {
            title: format!(
                "(a) average reward per step in each episode ({} runs; {which} highlighted)",
                runs.len()
            ),
            y_label: "average reward".into(),
            series: reward_series(&runs, chosen, k),
        }];
        let policy = m.settings.policy;
        let first = chosen.outcome.episodes.first();
        let dim = first.map_or(0, |e| e.theta.len());
        let leaves = first.map_or(0, |e| leaf_theta(policy, &e.theta).len());
        panels.push(Panel {
            title: format!(
                "(b) episodes since the last wall contact, run {} (circles: passes)",
                chosen.run
            ),
            y_label: "episodes".into(),
            series: since_contact_series(chosen, k),
        });
        if leaves > 0 {
            panels.push(Panel {
                title: "(c) effective leaf coefficients Theta_1..32 (eq. 32)".into(),
                y_label: "Theta".into(),
                series: parameter_series(chosen, policy, 0..leaves, true),
            });
            let mut start = 0;
            let mut layer = 1;
            while start < dim {
                let width = 1usize << layer;
                panels.push(Panel {
                    title: format!("layer {layer}: theta^{layer} ({width} parameters)"),
                    y_label: format!("theta^{layer}"),
                    series: parameter_series(
                        chosen,
                        policy,
                        start..(start + width).min(dim),
                        false,
                    ),
                });
                start += width;
                layer += 1;
            }
        } else {
            panels.push(Panel {
                title: format!("(c) policy parameters theta, run {}", chosen.run),
                y_label: "theta".into(),
                series: parameter_series(chosen, policy, 0..dim, false),
            });
        }
        let quick = if chosen
            .settings
            .get("quick")
            .and_then(|q| q.as_bool())
            .unwrap_or(false)
        {
            " [quick]"
        } else {
            ""
        };
        let stem = out
            .join(plan.name)
            .join(format!("{}-{}", plan.figure.0, m.name));
        draw_panels(
            &stem,
            &format!("{}: {}{quick}", plan.figure.1, m.label),
            "learning episode",
            &panels,
        )?;
    }
    Ok(())
}
