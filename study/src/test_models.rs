//! Models for the eval layer's unit tests.

use crate::behavior::{Component, Gmr, SedsParams};

/// f̂(x) = −x (one component): straight to every goal, so expected values are exact.
pub fn straight() -> Gmr {
    let p = SedsParams {
        dim: 3,
        components: vec![Component {
            prior: 1.0,
            mu_x: vec![0.0; 3],
            sigma_x: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            a: vec![-1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0],
        }],
    };
    Gmr::new(&p).unwrap_or_else(|e| panic!("{e}"))
}
