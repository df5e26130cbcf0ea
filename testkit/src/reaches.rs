//! A hand that reaches between goals the way the study's operators do (minimum-jerk moves
//! that bend sideways, a rest at every goal), as the CSV `publish --csv` replays: the input
//! of online adaptation's pipeline test and latency benchmark.

use std::fmt::Write;

/// Samples per reach and per rest, as multiples of the rate (1.5 s and 0.6 s).
const REACH_S: f64 = 1.5;
const REST_S: f64 = 0.6;

/// CSV rows (`x,y,z`) at `rate_hz`: a rest at `start`, then `reaches` reaches to the goals in
/// turn, each ending in a rest. Returns the text and its row count.
pub fn reaches_csv(
    start: [f64; 3],
    goals: &[[f64; 3]],
    reaches: usize,
    rate_hz: f64,
) -> (String, usize) {
    let add =
        |a: [f64; 3], b: [f64; 3], s: f64| [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]];
    let mut text = String::from("x,y,z\n");
    let mut rows = 0;
    let mut push = |p: [f64; 3], text: &mut String| {
        // Writing to a String cannot fail.
        let _ = writeln!(text, "{},{},{}", p[0], p[1], p[2]);
        rows += 1;
    };
    let (reach, rest) = ((REACH_S * rate_hz) as usize, (REST_S * rate_hz) as usize);
    let mut from = start;
    for _ in 0..rest {
        push(from, &mut text);
    }
    for r in 0..reaches {
        let to = goals[r % goals.len().max(1)];
        let d = [to[0] - from[0], to[1] - from[1], to[2] - from[2]];
        for i in 1..=reach {
            let s = i as f64 / reach as f64;
            let m = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
            let bend = 0.06 * (std::f64::consts::PI * m).sin();
            push(add(add(from, d, m), [0.0, 0.0, 1.0], bend), &mut text);
        }
        for _ in 0..rest {
            push(to, &mut text);
        }
        from = to;
    }
    (text, rows)
}
