//! Choosing among candidates (checkpoints, decoding rules) on held-out
//! configurations: each candidate's error on every (task, reading) as a
//! fraction of a reference's on the same configurations, and their mean.
//! The lowest mean is chosen (docs/RESULTS.md#choice). A fraction, not a
//! difference, so that a task with large errors (Double Straight) does not
//! outvote one with small ones (All Corners Inward).

use crate::{LabError, Report, paired};

/// One candidate's figures against the reference.
#[derive(Debug, Clone, PartialEq)]
pub struct Ranked {
    /// Its mean distance on each report, in the order given (mm).
    pub mean_mm: Vec<f64>,
    /// Each of those as a fraction of the reference's on the same report.
    pub fraction: Vec<f64>,
    /// The mean of the fractions: what is ranked (lower is better).
    pub mean_fraction: f64,
}

/// Ranks `candidates` against `reference`: each is a list of reports
/// matched position by position with the reference's (same task, same
/// configurations). Returns one `Ranked` per candidate, in the order given,
/// and the index of the lowest mean fraction (the first of equals).
pub fn rank(reference: &[Report], candidates: &[Vec<Report>]) -> Result<(Vec<Ranked>, usize), LabError> {
    if reference.is_empty() {
        return Err(LabError::Compare("the reference has no reports: give at least one".into()));
    }
    let mut ranked = Vec::with_capacity(candidates.len());
    for (k, reports) in candidates.iter().enumerate() {
        if reports.len() != reference.len() {
            return Err(LabError::Compare(format!(
                "candidate {} has {} reports, the reference {}: give each candidate the same tasks and readings",
                k + 1,
                reports.len(),
                reference.len()
            )));
        }
        let mut mean_mm = Vec::with_capacity(reports.len());
        let mut fraction = Vec::with_capacity(reports.len());
        for (r, base) in reports.iter().zip(reference) {
            // Same task, same configurations, in order.
            paired(r, base)?;
            if base.mean_mm <= 0.0 {
                return Err(LabError::Compare(format!(
                    "the reference's {} report has a mean of {} mm: a fraction of it means nothing; take another reference",
                    base.task, base.mean_mm
                )));
            }
            mean_mm.push(r.mean_mm);
            fraction.push(r.mean_mm / base.mean_mm);
        }
        let mean_fraction = fraction.iter().sum::<f64>() / fraction.len() as f64;
        ranked.push(Ranked { mean_mm, fraction, mean_fraction });
    }
    let best = (0..ranked.len())
        .min_by(|&a, &b| ranked[a].mean_fraction.total_cmp(&ranked[b].mean_fraction))
        .ok_or_else(|| LabError::Compare("no candidates to rank".into()))?;
    Ok((ranked, best))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{CaseResult, EvalCase};
    use foldsformer_sim::{ClothShape, Task};

    fn report(task: Task, errors: &[f64]) -> Report {
        let configs: Vec<CaseResult> = errors
            .iter()
            .enumerate()
            .map(|(k, &mean_mm)| CaseResult {
                case: EvalCase { cloth: ClothShape::Square { n: 50 + k }, rotate_deg: 0.0, seed: k as u64 },
                mean_mm,
                symmetric_mm: mean_mm,
                iou: 1.0,
                wrinkle_ratio: 0.1,
                policy_ms_per_step: 1.0,
                missed_grasps: 0,
            })
            .collect();
        let mean_mm = errors.iter().sum::<f64>() / errors.len() as f64;
        Report {
            task,
            policy: "test".into(),
            reading: None,
            mean_mm,
            std_mm: 0.0,
            symmetric_mean_mm: mean_mm,
            miou: 1.0,
            wrinkle_ratio: 0.1,
            policy_ms_per_step: 1.0,
            configs,
        }
    }

    #[test]
    fn the_lowest_mean_fraction_wins_not_the_lowest_total() {
        let reference = vec![report(Task::DoubleStraight, &[20.0, 20.0]), report(Task::AllCornersInward, &[4.0, 4.0])];
        // a: 5 mm better on Double Straight (0.75), 1 mm worse on All Corners Inward (1.25): 1.0.
        let a = vec![report(Task::DoubleStraight, &[15.0, 15.0]), report(Task::AllCornersInward, &[5.0, 5.0])];
        // b: level on Double Straight, 1 mm better on All Corners Inward (0.75): 0.875.
        let b = vec![report(Task::DoubleStraight, &[20.0, 20.0]), report(Task::AllCornersInward, &[3.0, 3.0])];
        let (ranked, best) = rank(&reference, &[a, b]).unwrap();
        assert_eq!(best, 1);
        assert!((ranked[0].mean_fraction - 1.0).abs() < 1e-12);
        assert!((ranked[1].mean_fraction - 0.875).abs() < 1e-12);
        assert_eq!(ranked[1].mean_mm, vec![20.0, 3.0]);
    }

    #[test]
    fn mismatched_candidates_are_refused() {
        let reference = vec![report(Task::DoubleStraight, &[20.0, 20.0])];
        let other_task = vec![report(Task::AllCornersInward, &[3.0, 3.0])];
        assert!(rank(&reference, &[other_task]).unwrap_err().to_string().contains("different tasks"));
        let fewer = vec![report(Task::DoubleStraight, &[3.0])];
        assert!(rank(&reference, &[fewer]).unwrap_err().to_string().contains("configurations"));
        let short = vec![];
        assert!(rank(&reference, &[short]).unwrap_err().to_string().contains("same tasks and readings"));
        assert!(rank(&reference, &[]).unwrap_err().to_string().contains("no candidates"));
        let zero = vec![report(Task::DoubleStraight, &[0.0, 0.0])];
        let c = vec![report(Task::DoubleStraight, &[1.0, 1.0])];
        assert!(rank(&zero, &[c]).unwrap_err().to_string().contains("take another reference"));
    }
}
