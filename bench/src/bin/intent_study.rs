//! The paper's study of the predictors, as markdown on stdout (the report puts it in
//! BENCHMARKS.md): the scenarios over several seeds, the memory-based cost that gives the
//! collinear bias, the window length sweep and the likelihood predictor's cap and gate.
//! Real motion (LASA) is `intent_learners`'s, step times are `scaling`'s: each figure has
//! one home.
//!
//! cargo run --release -p shared-intent-bench --bin intent_study

use std::fmt::Write as _;
use std::sync::Arc;
use std::time::Instant;

use clap::Parser;
use shared_intent::eval::evaluate::TIE_CONFIDENCE;
use shared_intent::eval::{
    build_scenario, evaluate, EvalOptions, Evaluation, Scenario, ScenarioOptions, Trajectory,
};
use shared_intent::intent::{LikelihoodConfig, MemoryCost, Method, PredictorConfig};
use shared_intent_bench::likelihood_form::{cap_and_gate, mixture_name};

#[derive(Debug, Parser)]
#[command(
    about = "Intent-inference study: the paper's scenarios, the memory-based cost, the window length"
)]
struct Args {
    /// Seeds of the simulated user for the scenarios (1..=seeds).
    #[arg(long, default_value_t = 5)]
    seeds: u64,
    /// Also print the likelihood predictor with its position evidence capped or gated, in
    /// every scenario (for reading; BENCHMARKS.md leaves it out to stay short).
    #[arg(long)]
    likelihood_variants: bool,
}

fn pct(v: Option<f64>) -> String {
    v.map_or_else(|| "–".into(), |x| format!("{:.1} %", 100.0 * x))
}

fn num(v: Option<f64>) -> String {
    v.map_or_else(|| "–".into(), |x| format!("{x:.1}"))
}

/// One seed's evaluation of a scenario.
struct Seeded {
    eval: Evaluation,
}

/// The scenario's own trajectories evaluated with `methods` under `config`, on its model.
fn evaluate_scenario(
    sc: &Scenario,
    methods: Vec<Method>,
    config: PredictorConfig,
) -> anyhow::Result<Evaluation> {
    let opts = EvalOptions {
        methods,
        config,
        keep_series: false,
    };
    Ok(evaluate(
        Arc::new(sc.model.gmr().clone()),
        &sc.goals,
        &sc.trajectories,
        &opts,
    )?)
}

fn scenario_runs(name: &str, seeds: u64, cfg: &PredictorConfig) -> anyhow::Result<Vec<Seeded>> {
    (1..=seeds)
        .map(|seed| {
            let sc = build_scenario(
                name,
                &ScenarioOptions {
                    seed,
                    ..Default::default()
                },
            )?;
            let eval = evaluate_scenario(&sc, Method::ALL.to_vec(), cfg.clone())?;
            Ok(Seeded { eval })
        })
        .collect()
}

fn stats(v: &[f64]) -> (f64, f64, f64) {
    let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (mean, lo, hi)
}

fn scenario_section(
    md: &mut String,
    seeds: u64,
    cfg: &PredictorConfig,
) -> anyhow::Result<Vec<(&'static str, Vec<Seeded>)>> {
    let mut all = Vec::new();
    writeln!(
        md,
        "### The paper's scenarios (simulated user, model learned from its demonstrations)\n"
    )?;
    writeln!(
        md,
        "Each scenario is generated for seeds 1..={seeds} of the simulated user (noise, start jitter, \
         demonstrations, hence a different learned model each time) and evaluated with the default \
         predictor config (N = {}, ε = {}). Accuracy: mean over seeds [min – max]. Lag after a change \
         of goal (steps until the prediction is the new goal and stays so for 5 steps): mean over the \
         changes that were followed, and the censored mean where a change never followed counts as the \
         steps that remained (a lower bound, comparable across methods). One seed reproduces with \
         `shared-intent scenario NAME --out DIR --seed S && shared-intent eval --model DIR/model.json \
         --goals DIR/goals.csv --trajectories DIR/traj.csv`.\n",
        cfg.window, cfg.epsilon
    )?;
    writeln!(
        md,
        "| scenario | method | accuracy mean [min – max over seeds] | lag mean (followed) | lag median | lag max | never followed | lag mean (censored) |"
    )?;
    writeln!(md, "| --- | --- | --- | --- | --- | --- | --- | --- |")?;
    for name in ["two-bins", "collinear", "unintended-right"] {
        let runs = scenario_runs(name, seeds, cfg)?;
        for m in Method::ALL {
            let acc: Vec<f64> = runs
                .iter()
                .filter_map(|r| r.eval.method(m).and_then(|x| x.accuracy))
                .collect();
            let (mean, lo, hi) = stats(&acc);
            // Pool the lags of all seeds.
            let mut lags = Vec::new();
            let mut never = 0;
            let mut changes = 0;
            let mut cens = Vec::new();
            for r in &runs {
                if let Some(x) = r.eval.method(m) {
                    for t in &x.trajectories {
                        lags.extend(t.lags.iter().flatten().map(|&l| l as f64));
                    }
                    never += x.lag.never;
                    changes += x.lag.changes;
                    if let Some(c) = x.lag.mean_censored {
                        cens.push(c * x.lag.changes as f64);
                    }
                }
            }
            lags.sort_by(f64::total_cmp);
            let lag_mean = (!lags.is_empty()).then(|| lags.iter().sum::<f64>() / lags.len() as f64);
            let median = (!lags.is_empty()).then(|| lags[lags.len() / 2]);
            let max = lags.last().copied();
            let censored = (changes > 0).then(|| cens.iter().sum::<f64>() / changes as f64);
            writeln!(
                md,
                "| {name} | {m} | {:.1} % [{:.1} – {:.1}] | {} | {} | {} | {never}/{changes} | {} |",
                100.0 * mean,
                100.0 * lo,
                100.0 * hi,
                if changes > 0 {
                    num(lag_mean)
                } else {
                    "–".into()
                },
                if changes > 0 {
                    num(median)
                } else {
                    "–".into()
                },
                if changes > 0 { num(max) } else { "–".into() },
                if changes > 0 {
                    num(censored)
                } else {
                    "–".into()
                },
            )?;
        }
        all.push((name, runs));
    }
    md.push('\n');
    Ok(all)
}

fn memory_cost_section(md: &mut String, cfg: &PredictorConfig) -> anyhow::Result<()> {
    writeln!(md, "### Which memory-based cost gives the collinear bias\n")?;
    writeln!(
        md,
        "`collinear`, seed 1: the user approaches the nearer Goal 1; and a straight approach along \
         the goals' line, from the same distance, to Goal 1 (60 steps). Share of scored steps on which the \
         memory-based predictor picks each goal (a tie predicts nothing) and the mean P(Goal 2). \
         Reproduce with `shared-intent eval ... --methods memory --config C.toml`, C.toml holding \
         `[memory]` `cost = \"path-length\"` or `cost = \"squared-steps\"`.\n"
    )?;
    let sc = build_scenario("collinear", &ScenarioOptions::default())?;
    let g1 = sc.goals.goals[0].position;
    let g2 = sc.goals.goals[1].position;
    // The same start distance, but exactly on the goals' line.
    let s = g1 + (g1 - g2).normalize() * sc.trajectories[0].positions[0].distance(g1);
    let straight = Trajectory {
        id: "straight".into(),
        times: (0..60).map(|i| i as f64 * 0.02).collect(),
        positions: (0..60).map(|i| s.lerp(g1, i as f64 / 59.0)).collect(),
        goals: vec![0; 60],
    };
    writeln!(
        md,
        "| approach | cost | Goal 1 (intended, near) | Goal 2 (far) | tie | mean P(Goal 2) |"
    )?;
    writeln!(md, "| --- | --- | --- | --- | --- | --- |")?;
    for (label, trs) in [
        ("simulated user (curved)", sc.trajectories.clone()),
        ("straight line", vec![straight]),
    ] {
        for cost in [MemoryCost::PathLength, MemoryCost::SquaredSteps] {
            let mut c = cfg.clone();
            c.memory.cost = cost;
            let opts = EvalOptions {
                methods: vec![Method::Memory],
                config: c,
                keep_series: true,
            };
            let e = evaluate(Arc::new(sc.model.gmr().clone()), &sc.goals, &trs, &opts)?;
            let (mut n1, mut n2, mut tie, mut n, mut p2) = (0, 0, 0, 0, 0.0);
            if let Some(r) = e.method(Method::Memory) {
                for t in &r.trajectories {
                    for p in t.probabilities.iter().skip(cfg.window - 1) {
                        n += 1;
                        p2 += p[1];
                        if (p[0] - p[1]).abs() <= TIE_CONFIDENCE {
                            tie += 1;
                        } else if p[0] > p[1] {
                            n1 += 1;
                        } else {
                            n2 += 1;
                        }
                    }
                }
            }
            let f = |x: usize| format!("{:.1} %", 100.0 * x as f64 / n.max(1) as f64);
            writeln!(
                md,
                "| {label} | {} | {} | {} | {} | {:.3} |",
                match cost {
                    MemoryCost::PathLength => "path length",
                    MemoryCost::SquaredSteps => "squared steps (default)",
                },
                f(n1),
                f(n2),
                f(tie),
                p2 / n.max(1) as f64
            )?;
        }
    }
    writeln!(
        md,
        "\nOn a straight approach the path-length cost cannot tell collinear goals apart (the \
         progress towards both is the same), while the squared cost prefers the farther goal; \
         along a curved path both lean to the farther goal, the squared cost more strongly.\n"
    )?;
    Ok(())
}

fn window_section(md: &mut String, cfg: &PredictorConfig) -> anyhow::Result<()> {
    writeln!(md, "### Window length N (two-bins, seed 1)\n")?;
    writeln!(
        md,
        "After a change of goal the window still holds N samples of the old motion, so SDD and SPD \
         follow in roughly N/2 steps; a longer window smooths noise. Reproduce a row with \
         `shared-intent eval ... --window N`.\n"
    )?;
    let sc = build_scenario("two-bins", &ScenarioOptions::default())?;
    writeln!(
        md,
        "| N | spd accuracy | spd lag mean | sdd accuracy | sdd lag mean |"
    )?;
    writeln!(md, "| --- | --- | --- | --- | --- |")?;
    for n in [6, 8, 10, 12, 16, 20, 30] {
        let mut c = cfg.clone();
        c.window = n;
        let e = evaluate_scenario(&sc, vec![Method::Spd, Method::Sdd], c)?;
        let g = |m| e.method(m);
        writeln!(
            md,
            "| {n} | {} | {} | {} | {} |",
            pct(g(Method::Spd).and_then(|r| r.accuracy)),
            num(g(Method::Spd).and_then(|r| r.lag.mean_censored)),
            pct(g(Method::Sdd).and_then(|r| r.accuracy)),
            num(g(Method::Sdd).and_then(|r| r.lag.mean_censored)),
        )?;
    }
    writeln!(md)?;
    Ok(())
}

/// For reading only, never for choosing (the settings are `intent_learners`'s
/// cross-validation on LASA): the likelihood predictor in its product form, with its position
/// evidence capped at L nats per observation or gated by the direction, and in its mixture
/// form with κ_in fitted to the model (the default) or fixed, in every scenario (seed 1), to
/// show what each trades.
fn evidence_cap_section(md: &mut String, cfg: &PredictorConfig) -> anyhow::Result<()> {
    writeln!(
        md,
        "### Likelihood: product or mixture form, cap L, gate by direction (seed 1)\n"
    )?;
    writeln!(
        md,
        "κ = {}, R = {} (the defaults) in every row; the default form is the mixture with κ_in \
         fitted to the model. For reading only: the settings are chosen by cross-validation on \
         LASA (the LASA intent benchmark). Reproduce a row with `shared-intent eval ... --config \
         C` where C holds `[likelihood]` with `inside_from_model = false` and `evidence_cap = L`, \
         `gate_position = true` or `inside_concentration = κ_in`.\n",
        cfg.likelihood.concentration, cfg.likelihood.outlier_radius
    )?;
    let scenarios = ["two-bins", "collinear", "unintended-right"];
    let built: Vec<_> = scenarios
        .iter()
        .map(|n| build_scenario(n, &ScenarioOptions::default()))
        .collect::<Result<_, _>>()?;
    writeln!(
        md,
        "| form | two-bins accuracy | two-bins lag mean | collinear accuracy | unintended-right accuracy |"
    )?;
    writeln!(md, "| --- | --- | --- | --- | --- |")?;
    let base = LikelihoodConfig {
        evidence_cap: None,
        gate_position: false,
        inside_concentration: None,
        inside_from_model: false,
        ..cfg.likelihood
    };
    let mut rows: Vec<LikelihoodConfig> = [
        (None, false),
        (Some(4.0), false),
        (Some(2.0), false),
        (Some(1.0), false),
        (Some(0.5), false),
        (None, true),
        (Some(1.0), true),
    ]
    .iter()
    .map(|&(evidence_cap, gate_position)| LikelihoodConfig {
        evidence_cap,
        gate_position,
        ..base
    })
    .collect();
    // The mixture with κ_in fitted to the model (the default) and fixed ones.
    rows.push(LikelihoodConfig {
        inside_from_model: true,
        ..base
    });
    for inside in [8.0, 16.0, 32.0, 64.0] {
        rows.push(LikelihoodConfig {
            inside_concentration: Some(inside),
            ..base
        });
    }
    for l in rows {
        let mut c = cfg.clone();
        c.likelihood = l;
        let mut cells = Vec::new();
        for (i, sc) in built.iter().enumerate() {
            let e = evaluate_scenario(sc, vec![Method::Likelihood], c.clone())?;
            let r = e.method(Method::Likelihood);
            cells.push(pct(r.and_then(|r| r.accuracy)));
            if i == 0 {
                cells.push(num(r.and_then(|r| r.lag.mean_censored)));
            }
        }
        writeln!(md, "| {} | {} |", form_of(&l), cells.join(" | "))?;
    }
    writeln!(md)?;
    Ok(())
}

/// A likelihood setting as the variants table names it.
fn form_of(l: &LikelihoodConfig) -> String {
    mixture_name(l).unwrap_or_else(|| format!("product, {}", cap_and_gate(l)))
}

fn mark(ok: bool) -> &'static str {
    if ok {
        "met"
    } else {
        "**not met**"
    }
}

/// Mean accuracy over seeds and pooled censored lag of a method in a scenario.
fn summary_of(runs: &[Seeded], m: Method) -> (f64, Option<f64>, Option<f64>) {
    let acc: Vec<f64> = runs
        .iter()
        .filter_map(|r| r.eval.method(m).and_then(|x| x.accuracy))
        .collect();
    let (mean, _, _) = stats(&acc);
    let (mut lag_sum, mut lag_n, mut cens_sum, mut changes) = (0.0, 0usize, 0.0, 0usize);
    for r in runs {
        if let Some(x) = r.eval.method(m) {
            for t in &x.trajectories {
                for l in t.lags.iter().flatten() {
                    lag_sum += *l as f64;
                    lag_n += 1;
                }
            }
            if let Some(c) = x.lag.mean_censored {
                cens_sum += c * x.lag.changes as f64;
                changes += x.lag.changes;
            }
        }
    }
    (
        mean,
        (lag_n > 0).then(|| lag_sum / lag_n as f64),
        (changes > 0).then(|| cens_sum / changes as f64),
    )
}

/// The likelihood predictor's targets in one row: it follows a change of goal in two-bins in
/// ≤ 6 steps on average and is right on ≥ 95 % of the steps of collinear and
/// unintended-right.
fn likelihood_target(
    md: &mut String,
    two_bins: Option<&[Seeded]>,
    collinear: Option<&[Seeded]>,
    unintended: Option<&[Seeded]>,
) -> anyhow::Result<()> {
    let (Some(tb), Some(co), Some(un)) = (two_bins, collinear, unintended) else {
        return Ok(());
    };
    let lk = summary_of(tb, Method::Likelihood);
    let lag = lk.2.unwrap_or(f64::INFINITY);
    let (c, u) = (
        summary_of(co, Method::Likelihood).0,
        summary_of(un, Method::Likelihood).0,
    );
    writeln!(md, "| likelihood: two-bins lag ≤ 6 steps on average; collinear and unintended-right right on ≥ 95 % of steps | two-bins {} censored ({:.1} % accurate); collinear {:.1} %; unintended-right {:.1} % | {} |",
        lk.2.map_or("–".into(), |l| format!("{l:.2}")), 100.0 * lk.0, 100.0 * c, 100.0 * u,
        mark(lag <= 6.0 && c >= 0.95 && u >= 0.95))?;
    Ok(())
}

fn targets(runs: &[(&'static str, Vec<Seeded>)]) -> anyhow::Result<String> {
    let mut md = String::new();
    writeln!(md, "### The paper's claims, as measured below\n")?;
    writeln!(md, "| target | measured | |")?;
    writeln!(md, "| --- | --- | --- |")?;
    let get = |name: &str| runs.iter().find(|r| r.0 == name).map(|r| &r.1[..]);
    if let Some(tb) = get("two-bins") {
        let a = |m| summary_of(tb, m);
        let (am, mm, sp, sd) = (
            a(Method::Amnesic),
            a(Method::Memory),
            a(Method::Spd),
            a(Method::Sdd),
        );
        let worst = am.0 < mm.0 && am.0 < sp.0 && am.0 < sd.0;
        writeln!(md, "| two-bins: amnesic worst | amnesic {:.1} %, memory {:.1} %, spd {:.1} %, sdd {:.1} % | {} |",
            100.0 * am.0, 100.0 * mm.0, 100.0 * sp.0, 100.0 * sd.0, mark(worst))?;
        writeln!(md, "| two-bins: SPD and SDD ≥ memory-based accuracy | spd {:.1} %, sdd {:.1} % vs {:.1} % | {} |",
            100.0 * sp.0, 100.0 * sd.0, 100.0 * mm.0, mark(sp.0 >= mm.0 && sd.0 >= mm.0))?;
        let lag = |x: (f64, Option<f64>, Option<f64>)| x.2.unwrap_or(f64::INFINITY);
        writeln!(md, "| two-bins: SPD, SDD follow a change in < 10 steps on average | spd {}, sdd {} (censored mean; followed only: {}, {}) | {} |",
            num(sp.2), num(sd.2), num(sp.1), num(sd.1), mark(lag(sp) < 10.0 && lag(sd) < 10.0))?;
        writeln!(md, "| two-bins: … and faster than memory-based | memory {} censored ({} followed only, {} of its changes never followed) | {} |",
            num(mm.2), num(mm.1),
            tb.iter().filter_map(|r| r.eval.method(Method::Memory)).map(|x| x.lag.never).sum::<usize>(),
            mark(lag(sp) < lag(mm) && lag(sd) < lag(mm)))?;
    }
    for name in ["collinear", "unintended-right"] {
        if let Some(r) = get(name) {
            let a = |m| summary_of(r, m).0;
            let per_seed_ok = r
                .iter()
                .filter(|s| {
                    [Method::Spd, Method::Sdd]
                        .iter()
                        .all(|&m| s.eval.method(m).and_then(|x| x.accuracy).unwrap_or(0.0) >= 0.9)
                })
                .count();
            writeln!(md, "| {name}: memory-based fooled, SPD and SDD right on ≥ 90 % of steps | memory {:.1} %; spd {:.1} %, sdd {:.1} % (both ≥ 90 % in {per_seed_ok} of {} seeds) | {} |",
                100.0 * a(Method::Memory), 100.0 * a(Method::Spd), 100.0 * a(Method::Sdd), r.len(),
                mark(a(Method::Memory) < 0.5 && a(Method::Spd) >= 0.9 && a(Method::Sdd) >= 0.9))?;
        }
    }
    likelihood_target(
        &mut md,
        get("two-bins"),
        get("collinear"),
        get("unintended-right"),
    )?;
    md.push('\n');
    writeln!(
        md,
        "How to read these: the scenario figures are means over seeds of a noisy simulated user \
         whose model is learned anew each time, so single seeds vary (see the min – max; a \
         target met on the mean can miss on one seed). The memory-based lag over the changes it \
         did follow is short only because it follows few of them; the censored mean counts the \
         rest. Real motion (LASA) and step times are in \
         their own sections.\n"
    )?;
    Ok(md)
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let cfg = PredictorConfig::default();
    let mut md = String::new();
    writeln!(
        md,
        "The predictors' defaults: N = {}, ε = {}, SPD horizon {}, memory-based cost squared \
         steps.\n",
        cfg.window, cfg.epsilon, cfg.spd.horizon
    )?;
    let t0 = Instant::now();
    let head = std::mem::take(&mut md);
    let runs = scenario_section(&mut md, args.seeds, &cfg)?;
    eprintln!("scenarios done ({:.0} s)", t0.elapsed().as_secs_f64());
    memory_cost_section(&mut md, &cfg)?;
    window_section(&mut md, &cfg)?;
    if args.likelihood_variants {
        evidence_cap_section(&mut md, &cfg)?;
    }
    eprintln!("sweeps done ({:.0} s)", t0.elapsed().as_secs_f64());
    let md = format!("{head}{}{md}", targets(&runs)?);
    print!("{md}");
    Ok(())
}
