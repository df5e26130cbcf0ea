//! How the likelihood benchmarks name a setting of the likelihood predictor: one place, so
//! the cross-validation's choices (`intent_learners`) and the variants table
//! (`intent_study --likelihood-variants`) name the same setting the same way.

use shared_intent::intent::LikelihoodConfig;

/// The mixture form's name (`mixture κ_in from the model, κ = 0, R = 4` or
/// `mixture κ_in = 32, κ = 2, R = 4`); `None` for the product form, whose name depends on
/// the table it stands in.
pub fn mixture_name(l: &LikelihoodConfig) -> Option<String> {
    let (k, r) = (l.concentration, l.outlier_radius);
    if l.inside_from_model {
        return Some(format!("mixture κ_in from the model, κ = {k}, R = {r}"));
    }
    l.inside_concentration
        .map(|inside| format!("mixture κ_in = {inside}, κ = {k}, R = {r}"))
}

/// The product form's cap and gate: `L = ∞`, `L = 2, gated`.
pub fn cap_and_gate(l: &LikelihoodConfig) -> String {
    let cap = l.evidence_cap.map_or("∞".into(), |c| c.to_string());
    let gate = if l.gate_position { ", gated" } else { "" };
    format!("L = {cap}{gate}")
}
