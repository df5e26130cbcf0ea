//! ROS time ↔ CLOCK_MONOTONIC, explicitly.
//!
//! ROS 2 stamps (`builtin_interfaces/Time`) are ROS time: the system clock (CLOCK_REALTIME,
//! ns since the Unix epoch) unless a node runs on simulated `/clock`, which the bridge does
//! not support. The pipeline stamps with CLOCK_MONOTONIC, which never jumps. The bridge
//! converts with the offset `realtime − monotonic` read at the moment of conversion (both
//! clocks read back to back, the monotonic one twice and averaged, so the offset is good to
//! the read time, ~50 ns). A slew or step of the system clock moves the offset; that is why
//! the bridge never converts a stamp it must echo back: a command carries the exact
//! `header.stamp` of its source pose, kept by sequence number, not converted twice.
//!
//! With a publisher on another host, its clock must agree with ours (chrony/NTP, as ROS
//! needs for tf anyway): the freshness checks judge its stamps against our system clock.

use super::msgs::Time;
const NS: i64 = 1_000_000_000;

/// The two clocks and their offset live with the pipeline's clock (the Foxglove view stamps
/// with them too, without ROS).
pub use shared_intent_runtime::clock::{offset_ns, realtime_ns};

/// A ROS stamp as ns since the epoch; `None` when `nanosec` is not below 10⁹ (not a time).
pub fn to_ns(t: Time) -> Option<i64> {
    (t.nanosec < NS as u32).then(|| t.sec as i64 * NS + t.nanosec as i64)
}

/// ns since the epoch as a ROS stamp (saturating at the i32 range of `sec`).
pub fn from_ns(ns: i64) -> Time {
    let sec = ns.div_euclid(NS).clamp(i32::MIN as i64, i32::MAX as i64);
    Time {
        sec: sec as i32,
        nanosec: ns.rem_euclid(NS) as u32,
    }
}

/// A ROS stamp on CLOCK_MONOTONIC with `offset` (see [`offset_ns`]); 0 when it falls before
/// the monotonic epoch (boot), which the contract refuses as a zero stamp.
pub fn ros_to_monotonic(ros_ns: i64, offset: i64) -> u64 {
    (ros_ns - offset).max(0) as u64
}

/// A CLOCK_MONOTONIC stamp as ROS time with `offset`.
pub fn monotonic_to_ros(mono_ns: u64, offset: i64) -> Time {
    from_ns(mono_ns as i64 + offset)
}

/// ROS time now.
pub fn now() -> Time {
    from_ns(realtime_ns())
}

/// A stamp in seconds, for a float array a plot reads.
pub fn seconds(t: Time) -> f64 {
    t.sec as f64 + t.nanosec as f64 * 1e-9
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stamps_round_trip_and_refuse_bad_nanoseconds() {
        for ns in [0i64, 1, NS - 1, 1_765_000_000_123_456_789, -5] {
            assert_eq!(to_ns(from_ns(ns)), Some(ns));
        }
        assert_eq!(
            to_ns(Time {
                sec: 1,
                nanosec: 1_000_000_000
            }),
            None
        );
    }

    #[test]
    fn monotonic_conversion_is_the_offset_both_ways() {
        let off = offset_ns();
        let mono = shared_intent_runtime::clock::monotonic_ns();
        let ros = monotonic_to_ros(mono, off);
        assert_eq!(ros_to_monotonic(to_ns(ros).unwrap(), off), mono);
        // ROS now is within a second of the converted monotonic now.
        let diff = to_ns(now()).unwrap() - to_ns(ros).unwrap();
        assert!(diff.abs() < NS, "{diff}");
        assert_eq!(ros_to_monotonic(0, off), 0);
    }
}
