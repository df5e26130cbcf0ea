//! `shared-intent study --adapt`: the adaptation curve per operator profile — prediction
//! accuracy, effort and time of the `default` assistance against the number of approaches
//! online adaptation has learned from, from the embedded default model (cold start) to the
//! operator's own, beside the model learned offline from 8 demonstrations
//! ([`crate::eval::study::adaptation`]).

use crate::eval::study::adaptation::{
    mean_by_profile, run_adaptation, AdaptationCurve, ADAPT_CHECKPOINTS, ADAPT_REPEATS,
};
use crate::eval::study::StudyOptions;

/// The bar: after 10 approaches within 2 points of the offline model.
const WITHIN: f64 = 0.02;

/// Runs the curves and prints them (a Markdown table per profile, or `--json`).
pub fn run(opts: &StudyOptions, json: bool) -> anyhow::Result<()> {
    let started = std::time::Instant::now();
    let curves = run_adaptation(opts, &ADAPT_CHECKPOINTS, ADAPT_REPEATS)?;
    let profiles = mean_by_profile(&curves);
    if json {
        let v = serde_json::json!({
            "adaptation": profiles,
            "adaptation_by_scene": curves,
            "checkpoints": ADAPT_CHECKPOINTS,
            "repeats": ADAPT_REPEATS,
            "seed": opts.seed,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print!("{}", table(&profiles));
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

/// One Markdown table per profile (the mean over its scenes), with the verdict at 10.
fn table(profiles: &[AdaptationCurve]) -> String {
    let mut out = String::new();
    for c in profiles {
        out.push_str(&format!(
            "\n**{}** (scenes {}; {} repetitions, {} practice reaches in all)\n\n",
            c.profile, c.scene, c.repeat, c.practice_reaches
        ));
        out.push_str("| model | approaches | accuracy | effort ratio | time ratio | success | wrong-goal | swapped / refused |\n");
        out.push_str("|---|---:|---:|---:|---:|---:|---:|---:|\n");
        let row = |name: &str, r: &crate::eval::study::adaptation::AdaptationRow| {
            format!(
                "| {name} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {} / {} |\n",
                r.approaches,
                r.accuracy,
                r.effort_ratio,
                r.time_ratio,
                r.success_rate,
                r.wrong_goal_rate,
                r.model_version,
                r.refused
            )
        };
        for r in &c.rows {
            out.push_str(&row("adapted", r));
        }
        out.push_str(&row("offline", &c.offline));
        if let Some(r) = c.rows.iter().find(|r| r.approaches == 10) {
            let (da, de) = (
                r.accuracy - c.offline.accuracy,
                r.effort_ratio - c.offline.effort_ratio,
            );
            let ok = da >= -WITHIN && de <= WITHIN;
            out.push_str(&format!(
                "\nafter 10 approaches: accuracy {da:+.3}, effort ratio {de:+.3} against offline \
                 (within {WITHIN}: {}); median refit {:.2} s\n",
                if ok { "yes" } else { "NO" },
                c.refit_median_s
            ));
        }
    }
    out
}
