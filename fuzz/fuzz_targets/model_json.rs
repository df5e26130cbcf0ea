//! Model files: any bytes are refused with an error or give a model whose f̂ is finite.
#![no_main]

use std::path::Path;

use glam::DVec3;
use libfuzzer_sys::fuzz_target;
use shared_intent::behavior::Model;

fuzz_target!(|data: &[u8]| {
    // The same steps as `Model::load` after reading the file.
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(m) = Model::from_json(text, Path::new("fuzz.json")) {
        for x in [DVec3::ZERO, DVec3::new(0.3, -0.2, 0.1), DVec3::splat(-1e6)] {
            assert!(m.gmr().velocity(x).is_finite(), "accepted model, f̂({x}) not finite");
        }
        // What was accepted must survive its own round trip.
        let again = Model::from_json(&m.to_json(), Path::new("again.json"));
        assert!(again.is_ok(), "round trip refused: {:?}", again.err());
    }
});
