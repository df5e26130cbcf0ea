//! Pipeline configuration: any text gives a config that validates, or an error.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use shared_intent::services::PipelineConfig;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(cfg) = PipelineConfig::from_toml(text, Path::new("fuzz.toml")) {
        assert!(cfg.validate().is_ok());
        assert!(cfg.period_ns() > 0);
        // What `run` hands to its children must load again as the same config.
        let again = PipelineConfig::from_toml(&cfg.to_toml(), Path::new("again.toml"));
        assert_eq!(again.ok().as_ref(), Some(&cfg));
    }
});
