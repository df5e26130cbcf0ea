//! The Franka Emika Panda: kinematics and limits as Franka publishes them.
//!
//! Sources (checked December 2026):
//! - Kinematics: the modified DH table of the Franka Control Interface documentation
//!   ("Robot and interface specifications", frankaemika.github.io/docs/control_parameters.html),
//!   the same geometry as `franka_description`'s `panda_arm.urdf` (Apache-2.0) and as the
//!   `franka_panda/panda.urdf` PyBullet ships; the tool point is that URDF's
//!   `panda_grasptarget` (0.105 m beyond the 0.107 m flange, hand turned −π/4).
//! - Limits: the same page's table "Limits for Panda" (joint position, velocity,
//!   acceleration and jerk). PyBullet's URDF has wider position limits (e.g. ±2.9671 rad
//!   for joint 1); Franka's are the ones its controller enforces, so they are used here.
//!
//! Why a DH table and not the URDF through a URDF crate: the chain is seven numbers per
//! joint that Franka publishes; a URDF reader would add an XML parser and a second nalgebra
//! version to the main job for the same numbers. The independent check is PyBullet's URDF
//! (`tests/integration/pybullet_panda.rs`): forward kinematics agree within 1 mm over random
//! configurations.

use super::kinematics::{Chain, DhRow, JOINTS};
use super::limits::JointLimits;

/// An arm model: its chain, its limits and the configuration it starts in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmModel {
    pub name: &'static str,
    pub chain: Chain,
    pub limits: JointLimits,
    /// The start: elbow up, hand pointing straight down, well inside every limit.
    pub home: [f64; JOINTS],
}

const FRAC_PI_2: f64 = std::f64::consts::FRAC_PI_2;

/// The Panda.
pub const PANDA: ArmModel = ArmModel {
    name: "panda",
    chain: Chain {
        rows: [
            DhRow {
                a: 0.0,
                d: 0.333,
                alpha: 0.0,
            },
            DhRow {
                a: 0.0,
                d: 0.0,
                alpha: -FRAC_PI_2,
            },
            DhRow {
                a: 0.0,
                d: 0.316,
                alpha: FRAC_PI_2,
            },
            DhRow {
                a: 0.0825,
                d: 0.0,
                alpha: FRAC_PI_2,
            },
            DhRow {
                a: -0.0825,
                d: 0.384,
                alpha: -FRAC_PI_2,
            },
            DhRow {
                a: 0.0,
                d: 0.0,
                alpha: FRAC_PI_2,
            },
            DhRow {
                a: 0.088,
                d: 0.0,
                alpha: FRAC_PI_2,
            },
        ],
        tool_z: 0.107 + 0.105,
        tool_yaw: -std::f64::consts::FRAC_PI_4,
    },
    limits: JointLimits {
        lower: [
            -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973,
        ],
        upper: [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973],
        velocity: [2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100],
        acceleration: [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0],
        jerk: [7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0],
    },
    // The hand 0.45 m in front of the base and 0.30 m above it, pointing down: from here
    // the hand reaches 0.15 m back and 0.30 m further forward with every joint at least
    // 0.24 rad from its limits at that height (checked with PyBullet's inverse kinematics),
    // room for the scenes' approaches of 0.3-0.45 m along the arm's x axis.
    home: [
        0.0,
        -0.264,
        0.0,
        -2.429,
        0.0,
        2.165,
        std::f64::consts::FRAC_PI_4,
    ],
};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn home_is_inside_the_limits_with_room() {
        for i in 0..JOINTS {
            let (lo, hi) = (PANDA.limits.lower[i], PANDA.limits.upper[i]);
            assert!(
                PANDA.home[i] > lo + 0.05 && PANDA.home[i] < hi - 0.05,
                "joint {i}"
            );
        }
    }
}
