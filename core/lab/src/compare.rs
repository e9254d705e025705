//! Reading evaluation reports side by side: the mean by rotation, and the
//! paired difference of two policies over the same configurations (the
//! figures of docs/RESULTS.md#table-1 and docs/HISTORY.md).

use crate::{LabError, Report};

/// The configurations of one rotation in a report.
#[derive(Debug, Clone, PartialEq)]
pub struct RotationRow {
    /// The rotation (deg).
    pub rotate_deg: f32,
    /// How many configurations have it.
    pub count: usize,
    /// Their mean particle distance to the demonstrator's final state (mm).
    pub mean_mm: f64,
    /// Their mean symmetric variant of it (mm).
    pub symmetric_mm: f64,
}

/// Mean distance per rotation, in the order the rotations first appear.
pub fn by_rotation(report: &Report) -> Vec<RotationRow> {
    let mut rows: Vec<RotationRow> = Vec::new();
    for c in &report.configs {
        let row = match rows.iter_mut().find(|r| r.rotate_deg == c.case.rotate_deg) {
            Some(row) => row,
            None => {
                rows.push(RotationRow { rotate_deg: c.case.rotate_deg, count: 0, mean_mm: 0.0, symmetric_mm: 0.0 });
                rows.last_mut().expect("just pushed")
            }
        };
        row.count += 1;
        row.mean_mm += c.mean_mm;
        row.symmetric_mm += c.symmetric_mm;
    }
    for row in &mut rows {
        row.mean_mm /= row.count as f64;
        row.symmetric_mm /= row.count as f64;
    }
    rows
}

/// The difference `a - b` of two reports' distances, configuration by
/// configuration (mm; negative: `a` is closer to the demonstrator).
#[derive(Debug, Clone, PartialEq)]
pub struct Paired {
    /// Configurations compared.
    pub count: usize,
    /// Mean of the differences (mm).
    pub mean_mm: f64,
    /// Its standard error: the sample standard deviation of the
    /// differences over the square root of their count (mm); `None` for a
    /// single configuration.
    pub std_error_mm: Option<f64>,
    /// Configurations where `a` is strictly closer.
    pub a_better: usize,
    /// Configurations where `b` is strictly closer.
    pub b_better: usize,
}

/// Pairs two reports of the same task over the same configurations, in
/// the same order (as two `eval` runs with the same `--configs` give).
pub fn paired(a: &Report, b: &Report) -> Result<Paired, LabError> {
    if a.task != b.task {
        return Err(LabError::Compare(format!(
            "the reports are of different tasks ({} and {}): compare evaluations of one task",
            a.task, b.task
        )));
    }
    if a.configs.len() != b.configs.len() {
        return Err(LabError::Compare(format!(
            "the reports have {} and {} configurations: compare evaluations made with the same --configs",
            a.configs.len(),
            b.configs.len()
        )));
    }
    if a.configs.is_empty() {
        return Err(LabError::Compare("the reports have no configurations".into()));
    }
    for (index, (x, y)) in a.configs.iter().zip(&b.configs).enumerate() {
        if x.case.cloth != y.case.cloth || x.case.rotate_deg != y.case.rotate_deg {
            return Err(LabError::Config {
                index,
                why: format!(
                    "the reports differ here ({} at {} deg against {} at {} deg): compare evaluations made with the same --configs",
                    x.case.cloth, x.case.rotate_deg, y.case.cloth, y.case.rotate_deg
                ),
            });
        }
    }
    let diffs: Vec<f64> = a.configs.iter().zip(&b.configs).map(|(x, y)| x.mean_mm - y.mean_mm).collect();
    let n = diffs.len() as f64;
    let mean_mm = diffs.iter().sum::<f64>() / n;
    let std_error_mm = (diffs.len() > 1).then(|| {
        let var = diffs.iter().map(|d| (d - mean_mm).powi(2)).sum::<f64>() / (n - 1.0);
        (var / n).sqrt()
    });
    Ok(Paired {
        count: diffs.len(),
        mean_mm,
        std_error_mm,
        a_better: diffs.iter().filter(|&&d| d < 0.0).count(),
        b_better: diffs.iter().filter(|&&d| d > 0.0).count(),
    })
}

/// A group of a report's configurations (a rotation band, a size band).
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// What the group holds, for example `45-90 deg` or `44-48 particles`.
    pub label: String,
    /// How many configurations.
    pub count: usize,
    /// Their mean particle distance to the demonstrator's final state (mm).
    pub mean_mm: f64,
    /// Their mean symmetric variant of it (mm).
    pub symmetric_mm: f64,
}

fn bands(report: &Report, key: impl Fn(&crate::CaseResult) -> (i64, String)) -> Vec<Band> {
    let mut groups: Vec<(i64, Band)> = Vec::new();
    for c in &report.configs {
        let (order, label) = key(c);
        let band = match groups.iter_mut().find(|(o, _)| *o == order) {
            Some((_, b)) => b,
            None => {
                groups.push((order, Band { label, count: 0, mean_mm: 0.0, symmetric_mm: 0.0 }));
                &mut groups.last_mut().expect("just pushed").1
            }
        };
        band.count += 1;
        band.mean_mm += c.mean_mm;
        band.symmetric_mm += c.symmetric_mm;
    }
    groups.sort_by_key(|(o, _)| *o);
    groups
        .into_iter()
        .map(|(_, mut b)| {
            b.mean_mm /= b.count as f64;
            b.symmetric_mm /= b.count as f64;
            b
        })
        .collect()
}

/// The configurations in rotation bands `width_deg` wide from 0 deg
/// (rotations taken modulo 360), in order of rotation.
pub fn by_rotation_band(report: &Report, width_deg: f32) -> Vec<Band> {
    let width = width_deg.max(1.0);
    bands(report, |c| {
        // rem_euclid of a tiny negative angle rounds to 360 in f32: fold it to 0.
        let deg = c.case.rotate_deg.rem_euclid(360.0) % 360.0;
        let k = (deg / width).floor() as i64;
        (k, format!("{}-{} deg", k as f32 * width, (k + 1) as f32 * width))
    })
}

/// The configurations by cloth size: a grid's long side in bands that
/// start at each of `starts` (particles, ascending); garments in one band.
pub fn by_size_band(report: &Report, starts: &[usize]) -> Vec<Band> {
    bands(report, |c| {
        let Some(side) = c.case.cloth.long_side() else { return (0, "one size".to_string()) };
        let Some(k) = starts.iter().rposition(|&s| side >= s) else {
            return (-1, format!("<{} particles", starts.first().copied().unwrap_or(side)));
        };
        let end = starts.get(k + 1).map_or_else(|| "+".to_string(), |e| format!("-{}", e - 1));
        (k as i64, format!("{}{end} particles", starts[k]))
    })
}

/// A policy's error off the paper's grid against its error on it: the
/// figures of docs/RESULTS.md#generalisation.
#[derive(Debug, Clone, PartialEq)]
pub struct Generalisation {
    /// Mean over the paper's configurations (mm).
    pub paper_mm: f64,
    /// Mean over the other set's (mm).
    pub pose_mm: f64,
    /// The other set's symmetric variant (mm).
    pub pose_symmetric_mm: f64,
    /// Its rotation bands, 45 deg wide.
    pub rotation_bands: Vec<Band>,
    /// Its size bands.
    pub size_bands: Vec<Band>,
}

impl Generalisation {
    /// `pose_mm / paper_mm`.
    pub fn ratio(&self) -> f64 {
        self.pose_mm / self.paper_mm
    }

    /// The rotation band with the highest mean, and its mean over `paper_mm`.
    pub fn worst_rotation_band(&self) -> Option<(&Band, f64)> {
        self.rotation_bands
            .iter()
            .max_by(|a, b| a.mean_mm.total_cmp(&b.mean_mm))
            .map(|b| (b, b.mean_mm / self.paper_mm))
    }
}

/// Size bands of the `pose` set: 44 and 48, 52 and 56, 60 and 64 particles.
pub const POSE_SIZE_BANDS: [usize; 3] = [44, 52, 60];

/// `pose` (a report on another set, `--configs pose`) set against `paper`
/// (the same policy and task on the paper's configurations).
pub fn generalisation(pose: &Report, paper: &Report) -> Result<Generalisation, LabError> {
    if pose.task != paper.task {
        return Err(LabError::Compare(format!(
            "the reports are of different tasks ({} and {}): give the same task's two evaluations",
            pose.task, paper.task
        )));
    }
    // The same network: the same weights digest (names may spell the path differently).
    let digest = |r: &Report| r.policy.rsplit_once('@').map_or(r.policy.clone(), |(_, d)| d.to_string());
    if digest(pose) != digest(paper) {
        return Err(LabError::Compare(format!(
            "the reports are of different policies ({} and {}): give the same policy's two evaluations",
            pose.policy, paper.policy
        )));
    }
    if pose.configs.is_empty() || paper.configs.is_empty() {
        return Err(LabError::Compare("a report has no configurations".into()));
    }
    if !(paper.mean_mm > 0.0) {
        return Err(LabError::Compare(format!(
            "the paper's report has a mean of {} mm: a ratio to it means nothing (an oracle?)",
            paper.mean_mm
        )));
    }
    Ok(Generalisation {
        paper_mm: paper.mean_mm,
        pose_mm: pose.mean_mm,
        pose_symmetric_mm: pose.symmetric_mean_mm,
        rotation_bands: by_rotation_band(pose, 45.0),
        size_bands: by_size_band(pose, &POSE_SIZE_BANDS),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{CaseResult, EvalCase};
    use foldsformer_sim::{ClothShape, Task};

    fn report(task: Task, cases: &[(usize, f32, f64)]) -> Report {
        let configs: Vec<CaseResult> = cases
            .iter()
            .enumerate()
            .map(|(k, &(n, rotate_deg, mean_mm))| CaseResult {
                case: EvalCase { cloth: ClothShape::Square { n }, rotate_deg, seed: k as u64 },
                mean_mm,
                symmetric_mm: mean_mm / 2.0,
                iou: 1.0,
                wrinkle_ratio: 0.1,
                policy_ms_per_step: 1.0,
                missed_grasps: 0,
            })
            .collect();
        Report {
            task,
            policy: "test".into(),
            reading: None,
            mean_mm: 0.0,
            std_mm: 0.0,
            symmetric_mean_mm: 0.0,
            miou: 1.0,
            wrinkle_ratio: 0.1,
            policy_ms_per_step: 1.0,
            configs,
        }
    }

    #[test]
    fn rotations_are_averaged_in_the_order_they_appear() {
        let r = report(Task::DoubleTriangle, &[(50, 0.0, 10.0), (50, 30.0, 40.0), (51, 0.0, 20.0), (51, 30.0, 60.0)]);
        let rows = by_rotation(&r);
        assert_eq!(rows.len(), 2);
        assert_eq!((rows[0].rotate_deg, rows[0].count, rows[0].mean_mm, rows[0].symmetric_mm), (0.0, 2, 15.0, 7.5));
        assert_eq!((rows[1].rotate_deg, rows[1].count, rows[1].mean_mm), (30.0, 2, 50.0));
    }

    #[test]
    fn the_paired_difference_and_its_standard_error_are_the_textbook_ones() {
        let cases = |m: [f64; 4]| [(50, 0.0, m[0]), (50, 30.0, m[1]), (51, 0.0, m[2]), (51, 30.0, m[3])];
        let a = report(Task::DoubleTriangle, &cases([10.0, 20.0, 30.0, 40.0]));
        let b = report(Task::DoubleTriangle, &cases([12.0, 26.0, 30.0, 38.0]));
        let p = paired(&a, &b).unwrap();
        // Differences -2, -6, 0, +2: mean -1.5, sample variance 35/3.
        assert_eq!((p.count, p.a_better, p.b_better), (4, 2, 1));
        assert!((p.mean_mm + 1.5).abs() < 1e-12);
        assert!((p.std_error_mm.unwrap() - (35.0f64 / 3.0 / 4.0).sqrt()).abs() < 1e-12);
        let same = paired(&a, &a).unwrap();
        assert_eq!((same.mean_mm, same.std_error_mm, same.a_better, same.b_better), (0.0, Some(0.0), 0, 0));
        let one = report(Task::DoubleTriangle, &[(50, 0.0, 1.0)]);
        assert_eq!(paired(&one, &one).unwrap().std_error_mm, None);
    }

    #[test]
    fn bands_group_rotations_modulo_a_turn_and_sizes_by_their_long_side() {
        let mut r = report(
            Task::DoubleTriangle,
            &[(44, 0.0, 10.0), (48, 30.0, 20.0), (52, 45.0, 35.0), (64, 360.0, 40.0), (60, 400.0, 50.0)],
        );
        r.mean_mm = 30.0;
        let rot = by_rotation_band(&r, 45.0);
        let got: Vec<_> = rot.iter().map(|b| (b.label.as_str(), b.count, b.mean_mm)).collect();
        assert_eq!(got, [("0-45 deg", 4, 30.0), ("45-90 deg", 1, 35.0)]);
        let size = by_size_band(&r, &POSE_SIZE_BANDS);
        let got: Vec<_> = size.iter().map(|b| (b.label.as_str(), b.count, b.mean_mm)).collect();
        assert_eq!(got, [("44-51 particles", 2, 15.0), ("52-59 particles", 1, 35.0), ("60+ particles", 2, 45.0)]);
        let mut paper = report(Task::DoubleTriangle, &[(50, 0.0, 20.0)]);
        paper.mean_mm = 20.0;
        let g = generalisation(&r, &paper).unwrap();
        assert_eq!(g.ratio(), 1.5);
        assert_eq!(g.worst_rotation_band().map(|(b, x)| (b.label.clone(), x)), Some(("45-90 deg".into(), 1.75)));
        let other = Report { policy: "foldsformer:other@1234".into(), ..paper.clone() };
        assert!(generalisation(&r, &other).unwrap_err().to_string().contains("different policies"));
        paper.mean_mm = 0.0;
        assert!(generalisation(&r, &paper).unwrap_err().to_string().contains("oracle"));
        // A cloth smaller than the first band has its own.
        let small = report(Task::DoubleTriangle, &[(30, -0.00001, 1.0)]);
        assert_eq!(by_size_band(&small, &POSE_SIZE_BANDS)[0].label, "<44 particles");
        assert_eq!(by_rotation_band(&small, 45.0)[0].label, "0-45 deg");
    }

    #[test]
    fn reports_of_other_tasks_or_configurations_are_refused() {
        let a = report(Task::DoubleTriangle, &[(50, 0.0, 1.0), (51, 30.0, 2.0)]);
        let other_task = report(Task::AllCornersInward, &[(50, 0.0, 1.0), (51, 30.0, 2.0)]);
        let fewer = report(Task::DoubleTriangle, &[(50, 0.0, 1.0)]);
        let other_cloth = report(Task::DoubleTriangle, &[(50, 0.0, 1.0), (52, 30.0, 2.0)]);
        assert!(paired(&a, &other_task).unwrap_err().to_string().contains("different tasks"));
        assert!(paired(&a, &fewer).unwrap_err().to_string().contains("2 and 1 configurations"));
        let e = paired(&a, &other_cloth).unwrap_err().to_string();
        assert!(e.starts_with("configuration 1:") && e.contains("same --configs"), "{e}");
    }
}
