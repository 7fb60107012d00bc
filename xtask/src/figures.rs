//! The paper's figures from the finished runs: learning curves like figures 5-7.

use std::path::Path;

use anyhow::Result;

use crate::experiments::{ExperimentPlan, FigureRun};
use crate::plots::{PALETTE, Panel, Series, draw_panels};
use crate::store::{RunRecord, load_runs};

/// Picks the run a figure shows: the best (earliest first pass) or a typical one (the median
/// first pass among runs with a pass; without any pass, the median final reward).
pub fn pick_run(runs: &[RunRecord], which: FigureRun) -> Option<&RunRecord> {
    let mut with_pass: Vec<&RunRecord> = runs
        .iter()
        .filter(|r| r.first_pass_episode.is_some())
        .collect();
    with_pass.sort_by_key(|r| (r.first_pass_episode, r.run));
    if !with_pass.is_empty() {
        return Some(match which {
            FigureRun::Best => with_pass[0],
            FigureRun::Typical => with_pass[(with_pass.len() - 1) / 2],
        });
    }
    let mut all: Vec<&RunRecord> = runs.iter().collect();
    let final_reward = |r: &RunRecord| {
        r.episodes
            .last()
            .map_or(f64::NEG_INFINITY, |e| e.average_reward)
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
                .episodes
                .iter()
                .map(|e| (e.episode as f64, e.average_reward))
                .collect(),
            color: PALETTE[7],
            markers: vec![],
            thin: true,
        })
        .collect();
    out.push(Series {
        label: format!("run {} (circles: passes)", chosen.run),
        points: chosen
            .episodes
            .iter()
            .map(|e| (e.episode as f64, e.average_reward))
            .collect(),
        color: PALETTE[color],
        markers: chosen
            .episodes
            .iter()
            .filter(|e| e.passes > 0)
            .map(|e| (e.episode as f64, e.average_reward))
            .collect(),
        thin: false,
    });
    out
}

fn parameter_series(chosen: &RunRecord, range: std::ops::Range<usize>, leaf: bool) -> Vec<Series> {
    range
        .clone()
        .map(|i| Series {
            label: if range.len() <= 8 {
                format!("theta_{}", i - range.start + 1)
            } else {
                String::new()
            },
            points: chosen
                .episodes
                .iter()
                .map(|e| {
                    let v = if leaf {
                        e.leaf_theta.get(i)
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
    vec![Series {
        label: String::new(),
        points: chosen
            .episodes
            .iter()
            .map(|e| (e.episode as f64, e.episodes_since_contact as f64))
            .collect(),
        color: PALETTE[color],
        markers: chosen
            .episodes
            .iter()
            .filter(|e| e.passes > 0)
            .map(|e| (e.episode as f64, e.episodes_since_contact as f64))
            .collect(),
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
        let dim = chosen.episodes.first().map_or(0, |e| e.theta.len());
        let leaves = chosen.episodes.first().map_or(0, |e| e.leaf_theta.len());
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
                series: parameter_series(chosen, 0..leaves, true),
            });
            let mut start = 0;
            let mut layer = 1;
            while start < dim {
                let width = 1usize << layer;
                panels.push(Panel {
                    title: format!("layer {layer}: theta^{layer} ({width} parameters)"),
                    y_label: format!("theta^{layer}"),
                    series: parameter_series(chosen, start..(start + width).min(dim), false),
                });
                start += width;
                layer += 1;
            }
        } else {
            panels.push(Panel {
                title: format!("(c) policy parameters theta, run {}", chosen.run),
                y_label: "theta".into(),
                series: parameter_series(chosen, 0..dim, false),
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
            .join(format!("{}-{}", plan.figure, m.name));
        draw_panels(
            &stem,
            &format!("{}: {}{quick}", plan.figure_title, m.label),
            "learning episode",
            &panels,
        )?;
    }
    Ok(())
}
