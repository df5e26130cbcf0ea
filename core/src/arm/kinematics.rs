//! Forward kinematics and the geometric Jacobian of a serial arm of revolute joints given
//! by its modified (Craig) Denavit–Hartenberg table, the convention Franka publishes the
//! Panda's kinematics in. Fixed-size nalgebra types: one step is a few hundred flops and
//! allocates nothing, so the actuator runs it at every 1 ms control step.

use nalgebra::{Matrix3, SMatrix, Vector3};

/// Joints of the arms this module models (the Panda has seven).
pub const JOINTS: usize = 7;

/// The geometric Jacobian of the end-effector point: rows 0–2 linear, 3–5 angular
/// velocity, both in the base frame.
pub type Jacobian = SMatrix<f64, 6, JOINTS>;

/// The flange's distance along the last joint's axis (Franka's 0.107 m), where the drawn
/// skeleton bends from the wrist into the tool.
pub const FLANGE_Z: f64 = 0.107;

/// One row of a modified DH table: the transform from the previous joint's frame is
/// `Rot_x(alpha) · Trans_x(a) · Trans_z(d) · Rot_z(theta)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DhRow {
    pub a: f64,
    pub d: f64,
    pub alpha: f64,
}

/// A serial arm: seven revolute joints, then a fixed flange distance along the last
/// joint's axis and a tool point further along it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chain {
    pub rows: [DhRow; JOINTS],
    /// Flange plus tool: the end-effector point lies this far along the last z axis.
    pub tool_z: f64,
    /// The tool's own rotation about the last z axis (the Panda hand sits at −π/4).
    pub tool_yaw: f64,
}

/// Position and orientation of the end effector in the base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub position: Vector3<f64>,
    pub rotation: Matrix3<f64>,
}

fn rot_x(angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

fn rot_z(angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

impl Chain {
    /// The frame of every joint (its origin and its z axis, the axis it turns about) and
    /// the end-effector pose, in the base frame.
    fn frames(&self, q: &[f64; JOINTS]) -> ([Vector3<f64>; JOINTS], [Vector3<f64>; JOINTS], Pose) {
        let mut r = Matrix3::identity();
        let mut p = Vector3::zeros();
        let mut origins = [Vector3::zeros(); JOINTS];
        let mut axes = [Vector3::zeros(); JOINTS];
        for (i, row) in self.rows.iter().enumerate() {
            // Rot_x(alpha) then Trans_x(a): the x axis is the parent's.
            let rx = r * rot_x(row.alpha);
            p += r * Vector3::new(row.a, 0.0, 0.0);
            p += rx * Vector3::new(0.0, 0.0, row.d);
            r = rx * rot_z(q[i]);
            origins[i] = p;
            axes[i] = r.column(2).into_owned();
        }
        let position = p + r * Vector3::new(0.0, 0.0, self.tool_z);
        let rotation = r * rot_z(self.tool_yaw);
        (origins, axes, Pose { position, rotation })
    }

    /// The points a drawing of the arm passes through at `q`, base frame: the base, the
    /// origin of every joint's frame (joints 1 and 2, 6 and 7 share one), the flange and the
    /// end-effector point. Consecutive points are joined by the links' lengths along the
    /// chain, so a line through them is the arm's skeleton.
    pub fn skeleton(&self, q: &[f64; JOINTS]) -> [Vector3<f64>; JOINTS + 3] {
        let (origins, axes, pose) = self.frames(q);
        let mut points = [Vector3::zeros(); JOINTS + 3];
        points[1..=JOINTS].copy_from_slice(&origins);
        // The flange: where the tool is mounted, 0.107 m along the last axis for the Panda;
        // drawn at the chain's tool distance when a chain has no separate flange.
        let flange = self.tool_z.min(FLANGE_Z);
        points[JOINTS + 1] = origins[JOINTS - 1] + axes[JOINTS - 1] * flange;
        points[JOINTS + 2] = pose.position;
        points
    }

    /// The end-effector pose at joint positions `q`.
    pub fn forward(&self, q: &[f64; JOINTS]) -> Pose {
        self.frames(q).2
    }

    /// The end-effector pose and the geometric Jacobian at `q`.
    pub fn jacobian(&self, q: &[f64; JOINTS]) -> (Pose, Jacobian) {
        let (origins, axes, pose) = self.frames(q);
        let mut j = Jacobian::zeros();
        for i in 0..JOINTS {
            let linear = axes[i].cross(&(pose.position - origins[i]));
            for k in 0..3 {
                j[(k, i)] = linear[k];
                j[(k + 3, i)] = axes[i][k];
            }
        }
        (pose, j)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::panda::PANDA;

    #[test]
    fn the_jacobian_is_the_derivative_of_the_forward_kinematics() {
        let q = [0.3, -0.4, 0.2, -2.0, 0.1, 1.9, 0.7];
        let (pose, j) = PANDA.chain.jacobian(&q);
        let h = 1e-7;
        for i in 0..JOINTS {
            let mut qh = q;
            qh[i] += h;
            let p = PANDA.chain.forward(&qh);
            let dp = (p.position - pose.position) / h;
            for k in 0..3 {
                assert!((dp[k] - j[(k, i)]).abs() < 1e-5, "joint {i} axis {k}");
            }
            // Angular part: R' Rᵀ ≈ [ω]× for a small step.
            let w = (p.rotation * pose.rotation.transpose() - Matrix3::identity()) / h;
            let omega = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
            for k in 0..3 {
                assert!(
                    (omega[k] - j[(k + 3, i)]).abs() < 1e-5,
                    "joint {i} angular {k}"
                );
            }
        }
    }

    #[test]
    fn the_skeleton_runs_from_the_base_to_the_end_effector() {
        let q = [0.3, -0.4, 0.2, -2.0, 0.1, 1.9, 0.7];
        let s = PANDA.chain.skeleton(&q);
        assert_eq!(s[0], Vector3::zeros());
        assert_eq!(s[1], Vector3::new(0.0, 0.0, 0.333));
        let tip = PANDA.chain.forward(&q).position;
        assert!((s[JOINTS + 2] - tip).norm() < 1e-12);
        // Flange to tool point: the rest of the tool distance.
        let tool = (s[JOINTS + 2] - s[JOINTS + 1]).norm();
        assert!(
            (tool - (PANDA.chain.tool_z - FLANGE_Z)).abs() < 1e-12,
            "{tool}"
        );
        // No link is longer than the longest of the table (0.384 m along, 0.0825 m across).
        for w in s.windows(2) {
            assert!((w[1] - w[0]).norm() <= (0.384f64.powi(2) + 0.0825f64.powi(2)).sqrt() + 1e-9);
        }
    }

    #[test]
    fn the_zero_configuration_is_the_published_one() {
        // All joints at zero: the arm stands upright, the flange 0.088 m forward of the
        // base axis and 0.333 + 0.316 + 0.384 − 0.107 m up (link 7 points down).
        let p = PANDA.chain.forward(&[0.0; JOINTS]).position;
        assert!((p.x - 0.088).abs() < 1e-12, "{p}");
        assert!(p.y.abs() < 1e-12, "{p}");
        assert!(
            (p.z - (0.333 + 0.316 + 0.384 - PANDA.chain.tool_z)).abs() < 1e-12,
            "{p}"
        );
    }
}
