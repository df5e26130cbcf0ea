//! The workspace box every command is bounded by: the hand may go anywhere inside it, and
//! the velocity towards a wall is limited to a gain times the distance left, so the hand
//! slows down into the wall instead of hitting it. A command the box changed is reported so
//! the actuator can count and log it by field.

/// Why a workspace was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WorkspaceError {
    #[error("workspace {field}: {value} is not finite")]
    NotFinite { field: &'static str, value: f64 },
    #[error("workspace min.{axis} = {min} is not below max.{axis} = {max}")]
    Empty { axis: char, min: f64, max: f64 },
    #[error("workspace approach gain {0} must be positive and finite (1/s)")]
    Gain(f64),
}

/// An axis-aligned box in the pipeline's frame, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Workspace {
    min: [f64; 3],
    max: [f64; 3],
    /// Velocity towards a wall at most this times the distance to it, 1/s.
    gain: f64,
}

/// The first wall a command was clipped at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Clip {
    /// 0, 1, 2 for x, y, z.
    pub axis: usize,
    /// The `max` wall (else `min`).
    pub upper: bool,
}

impl Clip {
    /// `velocity.x` and the wall, for logs: "velocity.x towards max.x".
    pub fn describe(&self) -> String {
        let axis = ['x', 'y', 'z'][self.axis];
        let wall = if self.upper { "max" } else { "min" };
        format!("velocity.{axis} towards {wall}.{axis}")
    }
}

const AXES: [char; 3] = ['x', 'y', 'z'];

impl Workspace {
    pub fn new(min: [f64; 3], max: [f64; 3], gain: f64) -> Result<Self, WorkspaceError> {
        for (field, v) in [("min", min), ("max", max)] {
            if let Some(&value) = v.iter().find(|c| !c.is_finite()) {
                return Err(WorkspaceError::NotFinite { field, value });
            }
        }
        for k in 0..3 {
            if min[k] >= max[k] {
                return Err(WorkspaceError::Empty {
                    axis: AXES[k],
                    min: min[k],
                    max: max[k],
                });
            }
        }
        if !(gain.is_finite() && gain > 0.0) {
            return Err(WorkspaceError::Gain(gain));
        }
        Ok(Self { min, max, gain })
    }

    pub fn min(&self) -> [f64; 3] {
        self.min
    }

    pub fn max(&self) -> [f64; 3] {
        self.max
    }

    pub fn contains(&self, p: [f64; 3]) -> bool {
        (0..3).all(|k| p[k] >= self.min[k] && p[k] <= self.max[k])
    }

    /// `velocity` bounded at `position`: towards each wall at most gain × the distance to
    /// it (none once at or past it); along and away from walls unchanged.
    pub fn clip(&self, position: [f64; 3], velocity: [f64; 3]) -> ([f64; 3], Option<Clip>) {
        let mut v = velocity;
        let mut first = None;
        for k in 0..3 {
            let up = (self.max[k] - position[k]).max(0.0) * self.gain;
            let down = (position[k] - self.min[k]).max(0.0) * self.gain;
            if v[k] > up {
                v[k] = up;
                first.get_or_insert(Clip {
                    axis: k,
                    upper: true,
                });
            } else if v[k] < -down {
                v[k] = -down;
                first.get_or_insert(Clip {
                    axis: k,
                    upper: false,
                });
            }
        }
        (v, first)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hand_driven_at_a_wall_slows_and_stays_inside() {
        let w = Workspace::new([-0.5, -0.5, 0.0], [0.5, 0.5, 0.5], 10.0).unwrap();
        let mut p = [0.0, 0.0, 0.25];
        let mut clipped = 0;
        for _ in 0..1000 {
            let (v, clip) = w.clip(p, [1.0, 0.0, -0.2]);
            clipped += clip.is_some() as usize;
            for k in 0..3 {
                p[k] += v[k] * 0.02;
            }
            assert!(w.contains(p), "{p:?}");
        }
        assert!(clipped > 900);
        assert!(p[0] > 0.499 && p[2] < 0.001, "{p:?}");
    }

    #[test]
    fn bad_boxes_are_refused_by_field() {
        let e = Workspace::new([0.0, 0.0, 0.0], [1.0, -1.0, 1.0], 10.0).unwrap_err();
        assert_eq!(e.to_string(), "workspace min.y = 0 is not below max.y = -1");
        assert!(Workspace::new([f64::NAN, 0.0, 0.0], [1.0; 3], 1.0).is_err());
        assert!(Workspace::new([0.0; 3], [1.0; 3], 0.0).is_err());
    }
}
