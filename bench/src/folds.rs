//! Leave-shapes-out cross-validation: the LASA shapes split into folds, every setting is
//! chosen on the other folds' shapes and reported on the fold's own, so that no figure
//! called "held-out" was ever used to choose anything.

/// The fold of the `index`-th shape (shapes in a fixed, sorted order): round robin, so each
/// fold holds shapes from the whole alphabet rather than one block.
pub fn fold_of(index: usize, folds: usize) -> usize {
    index % folds.max(1)
}

/// For each fold, the index of the candidate whose mean `score` over the shapes of the
/// *other* folds is lowest (`score[c][s]`: candidate c on shape s; NaN or infinite = not
/// admissible). Ties go to the earlier candidate, so list the simpler settings first.
/// `None` for a fold when no candidate is admissible on every tuning shape.
pub fn choose_per_fold(score: &[Vec<f64>], shapes: usize, folds: usize) -> Vec<Option<usize>> {
    (0..folds.max(1))
        .map(|f| {
            let tuning: Vec<usize> = (0..shapes).filter(|&s| fold_of(s, folds) != f).collect();
            choose_on(score, &tuning)
        })
        .collect()
}

/// The index of the candidate whose mean `score` over the shapes `tuning` is lowest (the
/// rule of [`choose_per_fold`] for one set of tuning shapes; with every shape, the setting
/// to ship once the held-out figures are reported). `None` when none is admissible.
pub fn choose_on(score: &[Vec<f64>], tuning: &[usize]) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (c, row) in score.iter().enumerate() {
        let values: Vec<f64> = tuning.iter().map(|&s| row[s]).collect();
        if values.is_empty() || values.iter().any(|v| !v.is_finite()) {
            continue;
        }
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        if best.is_none_or(|(_, b)| mean < b) {
            best = Some((c, mean));
        }
    }
    best.map(|(c, _)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fold_never_chooses_on_its_own_shapes() {
        // Candidate 1 is best on shapes of fold 0 only, candidate 0 elsewhere: fold 0 must
        // not see that and takes candidate 0; folds 1 and 2 see fold 0's shapes and
        // candidate 1's big advantage there.
        let shapes = 6;
        let score = vec![
            vec![1.0, 1.0, 1.0, 1.0, 1.0, 1.0],
            vec![0.0, 1.1, 1.1, -3.0, 1.1, 1.1],
        ];
        assert_eq!(
            choose_per_fold(&score, shapes, 3),
            vec![Some(0), Some(1), Some(1)]
        );
    }

    #[test]
    fn an_inadmissible_candidate_is_never_chosen() {
        // Candidate 0 fails on shape 0: fold 1 (tuned on shape 0) must take candidate 1,
        // fold 0 (tuned on shape 1 only) may take candidate 0.
        let score = vec![vec![f64::NAN, 0.0], vec![5.0, 5.0]];
        assert_eq!(choose_per_fold(&score, 2, 2), vec![Some(0), Some(1)]);
        let none = vec![vec![f64::INFINITY, f64::NAN]];
        assert_eq!(choose_per_fold(&none, 2, 2), vec![None, None]);
        // On all shapes candidate 0 is out (NaN on shape 0); on shape 1 alone it is best.
        assert_eq!(choose_on(&score, &[0, 1]), Some(1));
        assert_eq!(choose_on(&score, &[1]), Some(0));
        assert_eq!(choose_on(&score, &[]), None);
    }
}
