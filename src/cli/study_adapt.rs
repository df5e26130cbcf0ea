//! `shared-intent study --adapt`: the adaptation curve per operator profile — prediction
//! accuracy, effort and time of the `default` assistance against the number of approaches
//! online adaptation has learned from, from the embedded default model (cold start) to the
//! operator's own, beside the model learned offline from 8 demonstrations
//! ([`crate::eval::study::adaptation`]).

use crate::eval::study::adaptation::{
    difference_at, mean_by_profile, run_adaptation, AdaptationCurve, AdaptationRow,
    ADAPT_CHECKPOINTS, ADAPT_REPEATS,
};
use crate::eval::study::{Condition, StudyOptions};

/// The bar: after 10 approaches within 2 points of the offline model, read as no
/// worse than it by more than that (an adapted model that predicts better or saves more
/// effort than the recording session's has caught up with it).
const WITHIN: f64 = 0.02;

/// Runs the curves (`repeats` practice streams each, [`ADAPT_REPEATS`] by default, the
/// practice reaches under `practice`) and prints them (a Markdown table per profile, or
/// `--json`).
pub fn run(
    opts: &StudyOptions,
    repeats: Option<u32>,
    practice: Condition,
    json: bool,
) -> anyhow::Result<()> {
    let started = std::time::Instant::now();
    let repeats = repeats.map_or(ADAPT_REPEATS, |r| r as usize);
    let curves = run_adaptation(opts, &ADAPT_CHECKPOINTS, repeats, practice)?;
    let profiles = mean_by_profile(&curves);
    if json {
        let v = serde_json::json!({
            "adaptation": profiles,
            "adaptation_by_scene": curves,
            "checkpoints": ADAPT_CHECKPOINTS,
            "practice": practice,
            "repeats": repeats,
            "seed": opts.seed,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print!("{}", table(&profiles, &curves));
    }
    eprintln!(
        "adaptation curves of {} profiles × {} scenes ({} trials per point, seed {}) in {:.1} s",
        opts.profiles.len(),
        opts.scenes.len(),
        opts.trials,
        opts.seed,
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// One Markdown table: per profile, accuracy, effort and time at every checkpoint beside the
/// offline model, the difference at 10 approaches against the bar, then one line per profile
/// with success, wrong-goal rate and the models swapped in and refused at 10. Compact because
/// BENCHMARKS.md shows it whole; `--json` has every figure of every scene and repetition.
fn table(profiles: &[AdaptationCurve], curves: &[AdaptationCurve]) -> String {
    let Some(first) = profiles.first() else {
        return String::new();
    };
    let checkpoints: Vec<usize> = first.rows.iter().map(|r| r.approaches).collect();
    let mut out = String::from("| profile | measure |");
    for k in &checkpoints {
        out.push_str(&format!(" {k} |"));
    }
    out.push_str(" offline | at 10 − offline [95 %] |\n|---|---|");
    out.push_str(&"---:|".repeat(checkpoints.len() + 2));
    out.push('\n');
    let mut notes = String::new();
    type Measure = fn(&AdaptationRow) -> f64;
    // (name, value, which way is better where the bar applies; time is not in the bar)
    let measures: [(&str, Measure, Option<bool>); 3] = [
        ("accuracy", |r| r.accuracy, Some(true)),
        ("effort / none", |r| r.effort_ratio, Some(false)),
        ("time / none", |r| r.time_ratio, None),
    ];
    for c in profiles {
        let at10 = c.rows.iter().find(|r| r.approaches == 10);
        for (name, f, higher_is_better) in measures {
            out.push_str(&format!("| {} | {name} |", c.profile));
            for r in &c.rows {
                out.push_str(&format!(" {:.3} |", f(r)));
            }
            out.push_str(&format!(" {:.3} |", f(&c.offline)));
            if at10.is_some() {
                let d = difference_at(curves, &c.profile, 10, f);
                let ok = match higher_is_better {
                    Some(true) => d.mean >= -WITHIN,
                    Some(false) => d.mean <= WITHIN,
                    None => true,
                };
                out.push_str(&format!(
                    " {:+.3} [{:+.3}, {:+.3}]{} |\n",
                    d.mean,
                    d.lo,
                    d.hi,
                    if ok { "" } else { " (NOT within)" }
                ));
            } else {
                out.push_str(" - |\n");
            }
        }
        if let Some(r) = at10 {
            notes.push_str(&format!(
                " {}: success {:.3} ({:.3}), wrong-goal {:.3} ({:.3}), {} models swapped in and \
                 {} refused over the repetitions, median refit {:.2} s, {} practice reaches in all \
                 on {}.",
                c.profile,
                r.success_rate,
                c.offline.success_rate,
                r.wrong_goal_rate,
                c.offline.wrong_goal_rate,
                r.model_version,
                r.refused,
                c.refit_median_s,
                c.practice_reaches,
                c.scene,
            ));
        }
    }
    out.push_str(&format!(
        "\nThe bar: after 10 approaches accuracy and effort no worse than the offline model's \
         (8 demonstrations) by more than {WITHIN}, judged on the mean difference over the \
         repetitions (paired: each repetition's adapted and offline models on the same trials; \
         the interval is Student's t over them). Practice reaches under `{}`. At 10 \
         approaches (offline in brackets), {} repetitions:{notes}\n",
        first.practice.as_str(),
        first.repeat
    ));
    out
}
