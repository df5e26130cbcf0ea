//! Demonstration CSV (`learn --demos`): any bytes give demonstrations or an error.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use shared_intent::behavior::parse_demos;

fuzz_target!(|data: &[u8]| {
    if let Ok(set) = parse_demos(data, Path::new("fuzz.csv")) {
        assert!(set.dim == 2 || set.dim == 3);
        for d in &set.demos {
            assert!(d.len() >= 3);
            assert!(d.positions.iter().all(|p| p.is_finite()));
            assert!(d.velocities.iter().all(|v| v.is_finite()));
            assert!(d.times.windows(2).all(|w| w[1] > w[0]));
        }
    }
});
