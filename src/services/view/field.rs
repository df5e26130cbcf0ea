//! The model's field as arrows: the style of motion the assistance will follow towards each
//! goal, p = f̂(ξ − G) bounded by the speed limit (what infer plans, `assist::plan`), on a
//! grid in the horizontal plane through the goal. Sent on `/field` when a client subscribes
//! and when the goal set changes, not per frame: it depends only on the model and the goals.

use foxglove::schemas::{
    scene_entity_deletion, Color, SceneEntity, SceneEntityDeletion, SceneUpdate,
};
use glam::DVec3;

use super::scene::{arrow, WORLD};
use crate::behavior::Gmr;

/// Goals whose field is drawn (the first of the set): past a few the arrows hide the scene.
pub const MAX_FIELD_GOALS: usize = 8;
/// Grid points per side, and the grid's half width around the goal, m.
pub const GRID: usize = 7;
pub const HALF_WIDTH: f64 = 0.2;

fn timestamp(ns: u64) -> foxglove::schemas::Timestamp {
    foxglove::schemas::Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

/// The field's scene for `goals`: first a deletion of every earlier field entity (so a goal
/// that left the set loses its arrows), then one entity `field/<id>` per goal drawn.
pub fn build(gmr: &Gmr, speed_limit: f64, goals: &[(u32, [f64; 3])], time_ns: u64) -> SceneUpdate {
    let color = Color {
        r: 0.7,
        g: 0.5,
        b: 1.0,
        a: 0.55,
    };
    let step = 2.0 * HALF_WIDTH / (GRID - 1) as f64;
    let entities = goals
        .iter()
        .take(MAX_FIELD_GOALS)
        .map(|&(id, g)| {
            let goal = DVec3::from_array(g);
            let mut arrows = Vec::with_capacity(GRID * GRID);
            for i in 0..GRID {
                for j in 0..GRID {
                    let at = goal
                        + DVec3::new(
                            -HALF_WIDTH + i as f64 * step,
                            -HALF_WIDTH + j as f64 * step,
                            0.0,
                        );
                    let v = crate::assist::clamp_speed(gmr.velocity_towards(at, goal), speed_limit);
                    arrows.extend(arrow(at.to_array(), v.to_array(), color));
                }
            }
            SceneEntity {
                timestamp: Some(timestamp(time_ns)),
                frame_id: WORLD.into(),
                id: format!("field/{id}"),
                arrows,
                ..SceneEntity::default()
            }
        })
        .collect();
    SceneUpdate {
        deletions: vec![SceneEntityDeletion {
            timestamp: Some(timestamp(time_ns)),
            r#type: scene_entity_deletion::Type::All as i32,
            id: String::new(),
        }],
        entities,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrows_point_into_the_goal_of_a_stable_model() {
        let gmr = crate::services::defaults::model().unwrap().gmr().clone();
        let goals = [(7, [0.1, -0.2, 0.1])];
        let s = build(&gmr, 0.5, &goals, 0);
        assert_eq!(s.entities.len(), 1);
        assert_eq!(s.entities[0].id, "field/7");
        let arrows = &s.entities[0].arrows;
        // The centre of the grid is the goal itself, where a stable field is zero.
        assert!(arrows.len() >= GRID * GRID - 1, "{}", arrows.len());
        // Far from the goal the field heads towards it (the arrow's +x, rotated, against
        // the offset from the goal is negative).
        let corner = &arrows[0];
        let p = corner.pose.unwrap();
        let at = p.position.unwrap();
        let q = p.orientation.unwrap();
        // The arrow's direction: +x rotated by q.
        let dir = [
            1.0 - 2.0 * (q.y * q.y + q.z * q.z),
            2.0 * (q.x * q.y + q.w * q.z),
            2.0 * (q.x * q.z - q.w * q.y),
        ];
        let off = [at.x - 0.1, at.y + 0.2, at.z - 0.1];
        let dot: f64 = (0..3).map(|k| dir[k] * off[k]).sum();
        assert!(
            dot < 0.0,
            "the corner's arrow {dir:?} leads away from the goal"
        );
        let many: Vec<(u32, [f64; 3])> = (0..20).map(|i| (i, [i as f64, 0.0, 0.0])).collect();
        assert_eq!(build(&gmr, 0.5, &many, 0).entities.len(), MAX_FIELD_GOALS);
    }
}
