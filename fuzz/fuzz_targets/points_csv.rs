//! Point CSV (publisher replay and goal files): any text gives finite points or an error.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use shared_intent::services::source::parse_points;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(points) = parse_points(&text, Path::new("fuzz.csv")) {
        assert!(!points.is_empty());
        assert!(points.iter().flatten().all(|v| v.is_finite()));
    }
});
