//! Loading demonstrations: every error case names the problem, the file and, where there
//! is one, the line.

use std::path::Path;

use shared_intent::behavior::{load_demos, parse_demos, write_demos, BehaviorError, DemoSet};

fn parse(text: &str) -> Result<DemoSet, BehaviorError> {
    parse_demos(text.as_bytes(), Path::new("demo.csv"))
}

fn msg(r: Result<DemoSet, BehaviorError>) -> String {
    match r {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

const GOOD_2D: &str = "demo,t,x,y,vx,vy,ax\n\
0,0.0,2,1,-1,0,9\n0,0.1,1.5,1,-1,0,9\n0,0.2,1,1,-1,0,9\n0,0.3,0,0,0,0,9\n\
1,0.0,2,2,-1,0,9\n1,0.1,1.5,1,-1,0,9\n1,0.2,0,0,0,0,9\n";

#[test]
fn loads_lasa_file_as_it_is() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/lasa/Angle.csv");
    let set = load_demos(&path).unwrap();
    assert_eq!(set.dim, 2);
    assert_eq!(set.demos.len(), 7);
    assert!(set.demos.iter().all(|d| d.len() == 1000));
    assert!(set.warnings.is_empty(), "{:?}", set.warnings);
    // Recorded velocities are used as they are.
    assert!((set.demos[0].velocities[1].y - 0.641674).abs() < 1e-9);
}

#[test]
fn extra_columns_are_ignored_and_velocities_read() {
    let set = parse(GOOD_2D).unwrap();
    assert_eq!(set.dim, 2);
    assert_eq!(set.demos.len(), 2);
    assert_eq!(set.demos[0].len(), 4);
    assert_eq!(set.demos[1].velocities[0].x, -1.0);
}

#[test]
fn velocities_by_finite_differences_when_absent() {
    let set = parse("demo,t,x,y,z\n0,0,3,0,1\n0,0.5,2,0,1\n0,1.0,0,0,0\n").unwrap();
    assert_eq!(set.dim, 3);
    let v = &set.demos[0].velocities;
    assert!((v[0].x + 2.0).abs() < 1e-12);
    assert!((v[1].x + 4.0).abs() < 1e-12 && (v[1].z + 2.0).abs() < 1e-12);
    assert_eq!(v[2].length(), 0.0);
}

#[test]
fn round_trips_through_write_demos() {
    let set = parse(GOOD_2D).unwrap();
    let mut buf = Vec::new();
    write_demos(&set, &mut buf).unwrap();
    let text = String::from_utf8(buf).unwrap();
    assert!(text.starts_with("demo,t,x,y,vx,vy\n"));
    let back = parse(&text).unwrap();
    assert_eq!(back, set);
}

#[test]
fn missing_file() {
    let e = load_demos(Path::new("/definitely/not/here.csv")).unwrap_err();
    assert!(matches!(e, BehaviorError::Io { .. }));
    assert!(e.to_string().contains("/definitely/not/here.csv"), "{e}");
}

#[test]
fn missing_header() {
    let m = msg(parse("0,0,1,1\n0,0.1,0,0\n0,0.2,0,0\n"));
    assert!(m.contains("missing header"), "{m}");
    let m = msg(parse(""));
    assert!(m.contains("missing header"), "{m}");
}

#[test]
fn unknown_header() {
    let m = msg(parse("id,time,px,py\n0,0,1,1\n"));
    assert!(m.contains("unknown header") && m.contains("`demo`"), "{m}");
    let m = msg(parse("demo,t,x,z\n0,0,1,1\n"));
    assert!(m.contains("no column `y`"), "{m}");
}

#[test]
fn demo_with_fewer_than_three_samples() {
    let text = "demo,t,x,y\n0,0,2,1\n0,0.1,1,1\n0,0.2,0,0\n3,0,1,1\n3,0.1,0,0\n";
    let e = parse(text).unwrap_err();
    assert!(
        matches!(
            e,
            BehaviorError::DemoTooShort {
                demo: 3,
                samples: 2,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("demonstration 3 has 2 samples"));
}

#[test]
fn nan_and_infinite_values_name_the_line() {
    let m = msg(parse("demo,t,x,y\n0,0,2,1\n0,0.1,NaN,1\n0,0.2,0,0\n"));
    assert!(
        m.contains("line 3") && m.contains("`x`") && m.contains("not finite"),
        "{m}"
    );
    let m = msg(parse(
        "demo,t,x,y,vx,vy\n0,0,2,1,0,0\n0,0.1,1,1,0,0\n0,0.2,0,0,inf,0\n",
    ));
    assert!(m.contains("line 4") && m.contains("`vx`"), "{m}");
    let m = msg(parse("demo,t,x,y\n0,0,2,1\n0,0.1,abc,1\n0,0.2,0,0\n"));
    assert!(m.contains("line 3") && m.contains("not a number"), "{m}");
}

#[test]
fn mixed_dimensions() {
    // A 3-D header with a row lacking z.
    let e = parse("demo,t,x,y,z\n0,0,2,1,1\n0,0.1,1,1,\n0,0.2,0,0,0\n").unwrap_err();
    assert!(
        matches!(e, BehaviorError::DemoMixedDimensions { line: 3, .. }),
        "{e}"
    );
    // 3-D positions with 2-D velocities.
    let e = parse("demo,t,x,y,z,vx,vy\n0,0,2,1,1,0,0\n").unwrap_err();
    assert!(
        matches!(e, BehaviorError::DemoMixedDimensions { .. }),
        "{e}"
    );
    // A row with fewer fields than the header.
    let m = msg(parse("demo,t,x,y,z\n0,0,2,1,1\n0,0.1,1,1\n0,0.2,0,0,0\n"));
    assert!(m.contains("line 3"), "{m}");
}

#[test]
fn time_must_increase() {
    let m = msg(parse("demo,t,x,y\n0,0,2,1\n0,0,1,1\n0,0.2,0,0\n"));
    assert!(
        m.contains("line 3") && m.contains("does not increase"),
        "{m}"
    );
}

#[test]
fn demos_not_ending_at_a_common_target_warn_with_the_spread() {
    let text = "demo,t,x,y\n0,0,10,0\n0,1,5,0\n0,2,0,0\n1,0,10,10\n1,1,5,5\n1,2,4,0\n";
    let set = parse(text).unwrap();
    assert_eq!(set.warnings.len(), 1, "{:?}", set.warnings);
    let w = &set.warnings[0];
    assert!(
        w.contains("do not end at a common target") && w.contains("2.0000"),
        "{w}"
    );
}
