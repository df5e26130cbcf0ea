//! SEDS toolbox exports (`import-seds`): any text is refused or gives a stable, finite model.
#![no_main]

use glam::DVec3;
use libfuzzer_sys::fuzz_target;
use shared_intent::behavior::seds_import::{import_seds_text, parse_seds_text, ImportOptions};
use shared_intent::behavior::Model;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let _ = parse_seds_text(&text);
    if let Ok(imported) = import_seds_text(&text, &ImportOptions::default()) {
        if let Ok(m) = Model::new(imported.params, Default::default(), Default::default()) {
            for x in [DVec3::ZERO, DVec3::new(0.3, -0.2, 0.1), DVec3::splat(-1e6)] {
                assert!(m.gmr().velocity(x).is_finite());
            }
        }
    }
});
