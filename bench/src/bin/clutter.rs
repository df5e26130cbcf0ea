//! Goal-rich scenes: whether the predictors, and the confidence the assistance trusts, hold up
//! when goals crowd together (issue 27). For each clutter scene (`grid-8` … `grid-128`,
//! `shelf-32`, `random-32`: `shared-intent study --scene NAME` runs them closed-loop) the
//! novice's model is learned the study's way (12 unassisted demonstrations, seed 1), and
//! every predictor then runs along other unassisted reaches of the same operator (another
//! seed stream, never the model's), each heading for one goal:
//!
//! - top-1 and top-3 accuracy at 25, 50, 75 and 90 % of the time to arrival;
//! - when the prediction becomes right and stays right, as a fraction of the reach (a reach
//!   never settled counts 1);
//! - calibration of P(best) as the probability of being right: expected calibration error
//!   over 10 bins (ECE), and the reliability table of the largest scene;
//! - how often the assistance would be pulled the wrong way: samples whose confidence
//!   c = P(G*) − max other P exceeds 0.5 while G* is not the goal (confident and wrong).
//!
//! - the likelihood's evidence weight β (`likelihood.evidence_weight`), chosen here: P(best)'s
//!   ECE for each β of a grid on the calibration scenes (grid-8, grid-16, shelf-32), the β
//!   with the least mean ECE there, and its ECE on the other scenes (held out). The tempered
//!   posteriors are computed from the β = 1 run as P^β / Σ P^β, which is the predictor's own
//!   softmin at β for its uniform priors; the table above runs the code's default.
//!
//!     target/release/clutter [--scenes grid-8,grid-32] [--reaches 48] [--json]

use std::fmt::Write as _;

use anyhow::Context;
use clap::Parser;
use shared_intent::eval::data::{Goal, GoalSet};
use shared_intent::eval::operator::OperatorConfig;
use shared_intent::eval::study::{
    learn_operator_model, record_demonstrations, Scene, StudyOptions, CLUTTER_SCENES,
};
use shared_intent::eval::{evaluate, EvalOptions};
use shared_intent::intent::Method;

#[derive(Debug, Parser)]
struct Args {
    /// Scenes (built-in clutter scenes or scene files).
    #[arg(long, value_delimiter = ',', default_values_t = CLUTTER_SCENES.map(String::from))]
    scenes: Vec<String>,
    /// Operator profile (built-in name or TOML file).
    #[arg(long, default_value = "novice")]
    operator: String,
    /// Unassisted reaches scored per scene.
    #[arg(long, default_value_t = 48)]
    reaches: usize,
    /// Seed of the model's demonstrations; the scored reaches use seed + 1000.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print one JSON object instead of the tables.
    #[arg(long)]
    json: bool,
}

/// The scenes β is chosen on; every other scene is held out.
const CALIBRATION_SCENES: [&str; 3] = ["grid-8", "grid-16", "shelf-32"];
/// The evidence weights tried.
const BETAS: [f64; 8] = [1.0, 0.5, 0.3, 0.2, 0.15, 0.1, 0.07, 0.05];

/// The likelihood at one β in one scene.
#[derive(Debug, serde::Serialize)]
struct CalibrationRow {
    scene: String,
    calibration: bool,
    beta: f64,
    ece: f64,
    confident_wrong_rate: f64,
}

/// `m`'s posteriors tempered to β: P^β / Σ P^β per sample.
fn tempered(
    m: &shared_intent::eval::MethodReport,
    n: usize,
    beta: f64,
) -> shared_intent::eval::MethodReport {
    let mut t = m.clone();
    for tr in &mut t.trajectories {
        for p in &mut tr.probabilities {
            let sum: f64 = p[..n].iter().map(|v| v.powf(beta)).sum();
            for v in &mut p[..n] {
                *v = v.powf(beta) / sum;
            }
        }
    }
    t
}

/// The fractions of the time to arrival at which accuracy is read.
const AT: [f64; 4] = [0.25, 0.5, 0.75, 0.9];
/// Bins of the calibration.
const BINS: usize = 10;
/// Confidence above which the assistance pulls hard (the default arbitration's α rises
/// with it; `c > 0.5` is where one goal holds more than half of the mass above the next).
const CONFIDENT: f64 = 0.5;

/// One predictor in one scene.
#[derive(Debug, serde::Serialize)]
struct Row {
    scene: String,
    goals: usize,
    method: &'static str,
    reaches: usize,
    top1_at: [f64; 4],
    top3_at: [f64; 4],
    settled_fraction_mean: f64,
    never_settled: usize,
    ece: f64,
    confident_wrong_rate: f64,
    /// Per bin of P(best): samples, mean P(best), accuracy.
    #[serde(skip)]
    reliability: Vec<(usize, f64, f64)>,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let profile = OperatorConfig::load(&args.operator)
        .with_context(|| format!("operator {}", args.operator))?;
    let mut rows = Vec::new();
    let mut calibration = Vec::new();
    for name in &args.scenes {
        let scene = Scene::load(name, profile.rate_hz).with_context(|| format!("scene {name}"))?;
        eprintln!("{name}: learning the {} model", profile.name);
        let train = StudyOptions {
            seed: args.seed,
            profiles: vec![profile.clone()],
            scenes: vec![scene.clone()],
            ..StudyOptions::default()
        };
        let learned = learn_operator_model(&train, &profile, &scene)
            .with_context(|| format!("learning the model of {name}"))?;
        let test = StudyOptions {
            seed: args.seed + 1000,
            demos: args.reaches,
            ..train.clone()
        };
        let reaches = record_demonstrations(&test, &profile, &scene);
        anyhow::ensure!(
            !reaches.is_empty(),
            "{name}: the operator reached no goal unassisted"
        );
        let goals = GoalSet {
            dim: 3,
            goals: scene
                .goals
                .iter()
                .enumerate()
                .map(|(i, &position)| Goal {
                    id: i.to_string(),
                    position,
                })
                .collect(),
        };
        let opts = EvalOptions {
            methods: Method::ALL.to_vec(),
            config: train.predictor.clone(),
            keep_series: true,
        };
        eprintln!("{name}: {} reaches, every predictor", reaches.len());
        let eval = evaluate(learned.model.clone(), &goals, &reaches, &opts)
            .with_context(|| format!("evaluating {name}"))?;
        for m in &eval.methods {
            rows.push(score(name, scene.goals.len(), m, &reaches));
        }
        let mut untempered = train.predictor.clone();
        untempered.likelihood.evidence_weight = 1.0;
        let base = evaluate(
            learned.model.clone(),
            &goals,
            &reaches,
            &EvalOptions {
                methods: vec![Method::Likelihood],
                config: untempered,
                keep_series: true,
            },
        )
        .with_context(|| format!("evaluating {name} at β = 1"))?;
        let m = base.methods.first().context("no likelihood report")?;
        for beta in BETAS {
            let r = score(
                name,
                scene.goals.len(),
                &tempered(m, scene.goals.len(), beta),
                &reaches,
            );
            calibration.push(CalibrationRow {
                scene: name.clone(),
                calibration: CALIBRATION_SCENES.contains(&name.as_str()),
                beta,
                ece: r.ece,
                confident_wrong_rate: r.confident_wrong_rate,
            });
        }
    }
    let mean_ece = |beta: f64, on_calibration: bool| {
        let v: Vec<f64> = calibration
            .iter()
            .filter(|c| c.beta == beta && c.calibration == on_calibration)
            .map(|c| c.ece)
            .collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    };
    let chosen = BETAS
        .iter()
        .filter_map(|&b| mean_ece(b, true).map(|e| (b, e)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(b, _)| b);
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "rows": rows,
                "calibration": calibration,
                "chosen_evidence_weight": chosen,
            }))?
        );
    } else {
        print!("{}", markdown(&rows, &args));
        print!("{}", calibration_markdown(&calibration, chosen));
    }
    Ok(())
}

/// The goal indices sorted by probability, most probable first (ties by index).
fn ranked(p: &[f64]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..p.len()).collect();
    idx.sort_by(|&a, &b| p[b].total_cmp(&p[a]).then(a.cmp(&b)));
    idx
}

fn score(
    scene: &str,
    n: usize,
    m: &shared_intent::eval::MethodReport,
    reaches: &[shared_intent::eval::data::Trajectory],
) -> Row {
    let mut top1 = [0usize; 4];
    let mut top3 = [0usize; 4];
    let mut settled = Vec::new();
    let mut never = 0;
    let mut bins = vec![(0usize, 0.0f64, 0usize); BINS];
    let (mut samples, mut confident_wrong) = (0usize, 0usize);
    for (tr, s) in reaches.iter().zip(&m.trajectories) {
        let len = s.probabilities.len();
        if len == 0 {
            continue;
        }
        let truth = tr.goals[0];
        let ranks: Vec<Vec<usize>> = s.probabilities.iter().map(|p| ranked(&p[..n])).collect();
        for (j, f) in AT.iter().enumerate() {
            let k = ((f * len as f64) as usize).min(len - 1);
            top1[j] += usize::from(ranks[k][0] == truth);
            top3[j] += usize::from(ranks[k].iter().take(3).any(|&g| g == truth));
        }
        // The first sample from which the best goal is the truth to the end.
        match (0..len).rev().take_while(|&k| ranks[k][0] == truth).last() {
            Some(k) => settled.push(k as f64 / len as f64),
            None => {
                never += 1;
                settled.push(1.0);
            }
        }
        for (p, r) in s.probabilities.iter().zip(&ranks) {
            let best = r[0];
            let pb = p[best];
            let right = best == truth;
            let b = ((pb * BINS as f64) as usize).min(BINS - 1);
            bins[b].0 += 1;
            bins[b].1 += pb;
            bins[b].2 += usize::from(right);
            let second = r.get(1).map_or(0.0, |&g| p[g]);
            samples += 1;
            confident_wrong += usize::from(pb - second > CONFIDENT && !right);
        }
    }
    let total: usize = bins.iter().map(|b| b.0).sum();
    let ece = bins
        .iter()
        .filter(|b| b.0 > 0)
        .map(|&(c, sum, right)| {
            let (conf, acc) = (sum / c as f64, right as f64 / c as f64);
            c as f64 / total as f64 * (conf - acc).abs()
        })
        .sum();
    let r = reaches.len().max(1) as f64;
    Row {
        scene: scene.to_string(),
        goals: n,
        method: m.method.as_str(),
        reaches: reaches.len(),
        top1_at: top1.map(|c| c as f64 / r),
        top3_at: top3.map(|c| c as f64 / r),
        settled_fraction_mean: settled.iter().sum::<f64>() / settled.len().max(1) as f64,
        never_settled: never,
        ece,
        confident_wrong_rate: confident_wrong as f64 / samples.max(1) as f64,
        reliability: bins
            .iter()
            .map(|&(c, sum, right)| {
                let c1 = c.max(1) as f64;
                (c, sum / c1, right as f64 / c1)
            })
            .collect(),
    }
}

fn markdown(rows: &[Row], args: &Args) -> String {
    let mut s = format!(
        "clutter: operator {}, model from 12 unassisted demonstrations (seed {}), scored on up to {} other unassisted reaches per scene (seed {}), each to one goal\n\n",
        args.operator,
        args.seed,
        args.reaches,
        args.seed + 1000
    );
    s += "| scene | goals | method | reaches | top-1 at 25/50/75/90 % | top-3 at 25/50/75/90 % | settled at (mean fraction) | never settled | ECE of P(best) | confident & wrong |\n|---|---:|---|---:|---|---|---:|---:|---:|---:|\n";
    let pct = |v: &[f64; 4]| {
        v.iter()
            .map(|x| format!("{:.0}", 100.0 * x))
            .collect::<Vec<_>>()
            .join(" / ")
    };
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {:.2} | {} | {:.3} | {:.3} |",
            r.scene,
            r.goals,
            r.method,
            r.reaches,
            pct(&r.top1_at),
            pct(&r.top3_at),
            r.settled_fraction_mean,
            r.never_settled,
            r.ece,
            r.confident_wrong_rate
        );
    }
    // The reliability of the largest scene, per method.
    if let Some(largest) = rows.iter().map(|r| r.goals).max() {
        let of: Vec<&Row> = rows.iter().filter(|r| r.goals == largest).collect();
        if let Some(first) = of.first() {
            let _ = writeln!(
                s,
                "\nReliability in {} ({} goals): per bin of P(best), samples and accuracy (mean P(best) in the bin is its midpoint ± 0.05)\n",
                first.scene, largest
            );
            s += "| method |";
            for b in 0..BINS {
                let _ = write!(s, " {:.1}–{:.1} |", b as f64 / 10.0, (b + 1) as f64 / 10.0);
            }
            s += "\n|---|";
            s += &"---|".repeat(BINS);
            s += "\n";
            for r in of {
                let cells: Vec<String> = r
                    .reliability
                    .iter()
                    .map(|&(c, _, acc)| {
                        if c == 0 {
                            "-".into()
                        } else {
                            format!("{c}: {:.2}", acc)
                        }
                    })
                    .collect();
                let _ = writeln!(s, "| {} | {} |", r.method, cells.join(" | "));
            }
        }
    }
    s
}

/// The β table: ECE of P(best) per scene, calibration scenes first, and the choice.
fn calibration_markdown(rows: &[CalibrationRow], chosen: Option<f64>) -> String {
    let mut scenes: Vec<(&str, bool)> = Vec::new();
    for r in rows {
        if !scenes.iter().any(|(s, _)| *s == r.scene) {
            scenes.push((&r.scene, r.calibration));
        }
    }
    scenes.sort_by_key(|&(_, c)| !c);
    let mut s = String::from(
        "\nThe likelihood's evidence weight β: ECE of P(best) (confident & wrong) per scene; β is chosen by the least mean ECE on the calibration scenes (marked *), the others are held out.\n\n| β |",
    );
    for (name, cal) in &scenes {
        let _ = write!(s, " {name}{} |", if *cal { " *" } else { "" });
    }
    s += " mean calibration | mean held out |\n|---:|";
    s += &"---:|".repeat(scenes.len() + 2);
    s += "\n";
    for beta in BETAS {
        let mark = if Some(beta) == chosen {
            " (chosen)"
        } else {
            ""
        };
        let _ = write!(s, "| {beta}{mark} |");
        let mut sums = [(0.0, 0usize); 2];
        for (name, cal) in &scenes {
            match rows.iter().find(|r| r.scene == *name && r.beta == beta) {
                Some(r) => {
                    let _ = write!(s, " {:.3} ({:.2}) |", r.ece, r.confident_wrong_rate);
                    let k = usize::from(!*cal);
                    sums[k].0 += r.ece;
                    sums[k].1 += 1;
                }
                None => s += " – |",
            }
        }
        for (sum, n) in sums {
            if n > 0 {
                let _ = write!(s, " {:.3} |", sum / n as f64);
            } else {
                s += " – |";
            }
        }
        s += "\n";
    }
    let default = shared_intent::intent::PredictorConfig::default()
        .likelihood
        .evidence_weight;
    let _ = writeln!(
        s,
        "\nchosen β = {}; the code's default (`likelihood.evidence_weight`) is {default}{}",
        chosen.map_or("none".to_string(), |b| b.to_string()),
        if chosen == Some(default) {
            ""
        } else {
            " (NOT the choice)"
        }
    );
    s
}
