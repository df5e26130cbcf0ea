use shared_intent::behavior::Gmr;
use shared_intent::eval::speed::{goal_row, synthetic_params, time_step};
use shared_intent::intent::{Method, PredictorConfig};
use std::sync::Arc;
fn main() {
    let g = Arc::new(Gmr::new(&synthetic_params(3, 8, 7)).unwrap());
    let mut cfg = PredictorConfig {
        window: 20,
        ..Default::default()
    };
    cfg.spd.horizon = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(10);
    let t = time_step(Method::Spd, &cfg, g, &goal_row(8), 200, 200);
    println!("spd {:.1} us", t.median_ns / 1000.0);
}
