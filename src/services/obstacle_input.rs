//! The obstacle input infer and actuate share: the set in force starts as the config's
//! `[obstacles] spheres`; every new valid [`ObstacleSet`] on `PREFIX/obstacles` replaces it
//! whole (an empty one clears it), inflated by this stage's own `[obstacles] margin`; the
//! same set announced again (a writer refreshing its late joiners) changes nothing, so a
//! predictor's memory is not reset by a repeat.

use ipc_types::{IssueKind, ObstacleSet, MAX_OBSTACLES};
use shared_intent_core::assist::{Obstacles, Sphere, DEFAULT_APPROACH_GAIN};

use crate::runtime::Ctx;

/// The last set taken from the topic, to tell a new set from a repeat of it.
#[derive(Debug, Clone)]
pub struct ObstacleInput {
    margin: f64,
    current: Option<ObstacleSet>,
}

impl ObstacleInput {
    /// Sets from the topic are inflated by `margin` (the config's, already validated).
    pub fn new(margin: f64) -> Self {
        Self {
            margin,
            current: None,
        }
    }

    /// The obstacles of a (validated) `set`, or `None` when it repeats the set in force.
    /// A new set is noted with its version and size, so a log says when the scene changed.
    pub fn accept(&mut self, set: &ObstacleSet, ctx: &mut Ctx) -> Option<Obstacles> {
        if self.current.as_ref() == Some(set) {
            return None;
        }
        // A fixed array: taking a set allocates nothing, like every other input.
        let mut spheres = [Sphere::default(); MAX_OBSTACLES];
        let mut n = 0;
        for ((center, radius), slot) in set.spheres().zip(spheres.iter_mut()) {
            *slot = Sphere { center, radius };
            n += 1;
        }
        let spheres = &spheres[..n];
        match Obstacles::new(spheres, self.margin, DEFAULT_APPROACH_GAIN) {
            Ok(o) => {
                let detail = format_args!("version {}: {} spheres", set.version, spheres.len());
                ctx.note(IssueKind::ObstaclesChanged, "ObstacleSet", &detail);
                self.current = Some(*set);
                Some(o)
            }
            Err(e) => {
                // The runner validated the set; only an inconsistent margin could get here.
                ctx.refuse(IssueKind::OutOfRange, "ObstacleSet", &e);
                None
            }
        }
    }
}
