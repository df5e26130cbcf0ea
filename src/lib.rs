pub mod behavior;
pub mod intent;
