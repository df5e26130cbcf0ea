//! The full LASA handwriting set that the benchmarks read from `shared/datasets/lasa` beside
//! the checkout: every shape loads as the data README describes (7 demonstrations of 1000
//! samples, 2-D, each ending at the target), and the shape bundled under data/lasa is the
//! unchanged copy data/lasa/README.md says it is. Needs the shared data: fails under CI
//! without it (CI has it beside the clone), skips loudly elsewhere (tests/integration/common/peers.rs).

use crate::common;

use std::path::Path;

use shared_intent::behavior::load_demos;

#[test]
fn every_shared_shape_loads_as_documented_and_the_bundled_copy_is_unchanged() {
    let Some(dir) = common::peers::shared_lasa() else {
        return;
    };
    let mut shapes: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    shapes.sort();
    assert!(
        shapes.len() >= 20,
        "{} shapes in {}",
        shapes.len(),
        dir.display()
    );
    for path in &shapes {
        let set = load_demos(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let name = path.display();
        assert_eq!(set.dim, 2, "{name}");
        assert_eq!(set.demos.len(), 7, "{name}");
        for d in &set.demos {
            assert_eq!(d.len(), 1000, "{name} demo {}", d.index);
            let end = *d.positions.last().expect("samples");
            // "every demonstration ends at the target (0, 0)", in millimetres.
            assert!(end.length() < 1.0, "{name} demo {} ends at {end}", d.index);
        }
    }
    let bundled = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/lasa/Angle.csv");
    assert_eq!(
        std::fs::read(dir.join("Angle.csv")).expect("shared Angle.csv"),
        std::fs::read(&bundled).expect("bundled Angle.csv"),
        "data/lasa/Angle.csv is not the unchanged copy of the shared one"
    );
}
