//! Step by step against the demonstrator: how far each step's pick and
//! place land from the expert's on the same configuration, and which picks
//! went where the expert picks at another step (steps taken out of order),
//! and whether the places lean toward where the expert places at its other
//! steps (a policy that cannot tell the steps apart blurs them together).
//! Where Table I says how far the final state is, this says which step went
//! wrong and how.

use foldsformer_sim::PickPlace;

use crate::error::LabError;

/// A pick is out of order when it lies at most half as far from the
/// expert's pick of another step as from the expert's pick of its own step,
/// and at least this much nearer (mm): 10 mm is 1.6 particle spacings, well
/// above the picks' usual scatter of 2 to 4 mm on tasks done in order. (A
/// wide miss, far from every expert pick, is not out of order.)
pub const OUT_OF_ORDER_MARGIN_MM: f64 = 10.0;

/// One step, over the episodes that reached it.
#[derive(Debug, Clone, PartialEq)]
pub struct StepRow {
    /// The step (0-based).
    pub step: usize,
    /// Episodes in which both the policy and the expert took this step.
    pub episodes: usize,
    /// Distance from the policy's pick to the expert's (mm): median, mean.
    pub pick_mm: (f64, f64),
    /// Distance from the policy's place to the expert's (mm): median, mean.
    pub place_mm: (f64, f64),
    /// Picks of this step that were out of order.
    pub out_of_order: usize,
    /// The place's pull toward the expert's other places (mm): the policy's
    /// place minus the expert's, along the line from the expert's place to
    /// the mean of its places at the episode's other steps (positive: toward
    /// it), averaged over the episodes where that mean lies 1 mm or more from
    /// this step's place. `None` where there are none (a one-step task, or
    /// other places symmetric about this one).
    pub place_pull_mm: Option<f64>,
}

/// A pick that went nearer to where the expert picks at another step.
#[derive(Debug, Clone, PartialEq)]
pub struct OutOfOrder {
    /// The episode's index in the lists given.
    pub episode: usize,
    /// The policy's step (0-based).
    pub step: usize,
    /// The expert's step whose pick it lies nearest (0-based).
    pub expert_step: usize,
    /// Distance to the expert's pick of the same step (mm).
    pub own_mm: f64,
    /// Distance to the expert's pick of `expert_step` (mm).
    pub other_mm: f64,
}

/// The policy's actions set against the expert's, step by step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepComparison {
    /// One row per step, in order.
    pub rows: Vec<StepRow>,
    /// Every out-of-order pick, by episode then step.
    pub out_of_order: Vec<OutOfOrder>,
}

fn distance_mm(a: [f32; 2], b: [f32; 2]) -> f64 {
    1000.0 * f64::from(a[0] - b[0]).hypot(f64::from(a[1] - b[1]))
}

/// The component of `a - e` (mm) along the unit vector from `e` toward
/// `toward`, or `None` where `toward` is within 1 mm of `e`.
fn pull_mm(a: [f32; 2], e: [f32; 2], toward: [f64; 2]) -> Option<f64> {
    let u = [toward[0] - f64::from(e[0]), toward[1] - f64::from(e[1])];
    let len = u[0].hypot(u[1]);
    (len >= 1e-3).then(|| 1000.0 * (f64::from(a[0] - e[0]) * u[0] + f64::from(a[1] - e[1]) * u[1]) / len)
}

fn median_mean(values: &mut [f64]) -> (f64, f64) {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    let median = if n % 2 == 1 { values[n / 2] } else { 0.5 * (values[n / 2 - 1] + values[n / 2]) };
    (median, values.iter().sum::<f64>() / n as f64)
}

/// Sets each episode's actions (`policy[e]`) against the expert's on the
/// same configuration (`expert[e]`). A step counts where both took it.
pub fn by_step(policy: &[Vec<PickPlace>], expert: &[Vec<PickPlace>]) -> Result<StepComparison, LabError> {
    if policy.len() != expert.len() {
        return Err(LabError::Compare(format!(
            "{} episodes against the expert's {}: give the episodes of the same configurations",
            policy.len(),
            expert.len()
        )));
    }
    if policy.is_empty() {
        return Err(LabError::Compare("no episodes to compare".into()));
    }
    let steps = policy.iter().zip(expert).map(|(p, x)| p.len().min(x.len())).max().unwrap_or(0);
    let mut picks = vec![Vec::new(); steps];
    let mut places = vec![Vec::new(); steps];
    let mut pulls = vec![Vec::new(); steps];
    let mut out_of_order = Vec::new();
    for (episode, (p, x)) in policy.iter().zip(expert).enumerate() {
        for (step, (a, e)) in p.iter().zip(x).enumerate() {
            let own_mm = distance_mm(a.pick_m, e.pick_m);
            picks[step].push(own_mm);
            places[step].push(distance_mm(a.place_m, e.place_m));
            if x.len() > 1 {
                let n = (x.len() - 1) as f64;
                let others = x.iter().enumerate().filter(|&(k, _)| k != step).fold([0.0, 0.0], |m, (_, o)| {
                    [m[0] + f64::from(o.place_m[0]) / n, m[1] + f64::from(o.place_m[1]) / n]
                });
                pulls[step].extend(pull_mm(a.place_m, e.place_m, others));
            }
            let nearest = x
                .iter()
                .enumerate()
                .filter(|&(k, _)| k != step)
                .map(|(k, o)| (k, distance_mm(a.pick_m, o.pick_m)))
                .min_by(|u, v| u.1.total_cmp(&v.1));
            if let Some((expert_step, other_mm)) =
                nearest.filter(|&(_, d)| d <= own_mm - OUT_OF_ORDER_MARGIN_MM && d <= own_mm / 2.0)
            {
                out_of_order.push(OutOfOrder { episode, step, expert_step, own_mm, other_mm });
            }
        }
    }
    let rows = (0..steps)
        .map(|step| StepRow {
            step,
            episodes: picks[step].len(),
            pick_mm: median_mean(&mut picks[step]),
            place_mm: median_mean(&mut places[step]),
            out_of_order: out_of_order.iter().filter(|o| o.step == step).count(),
            place_pull_mm: (!pulls[step].is_empty())
                .then(|| pulls[step].iter().sum::<f64>() / pulls[step].len() as f64),
        })
        .collect();
    Ok(StepComparison { rows, out_of_order })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn act(pick: [f32; 2], place: [f32; 2]) -> PickPlace {
        PickPlace { pick_m: pick, place_m: place }
    }

    /// Two steps: the near-left corner to the centre, then the far-right one.
    fn expert() -> Vec<PickPlace> {
        vec![act([-0.15, -0.15], [0.0, 0.0]), act([0.15, 0.15], [0.0, 0.0])]
    }

    #[test]
    fn the_expert_against_itself_agrees_everywhere() {
        let c = by_step(&[expert(), expert()], &[expert(), expert()]).unwrap();
        assert_eq!(c.rows.len(), 2);
        for row in &c.rows {
            assert_eq!((row.episodes, row.pick_mm, row.place_mm, row.out_of_order), (2, (0.0, 0.0), (0.0, 0.0), 0));
        }
        assert!(c.out_of_order.is_empty());
    }

    #[test]
    fn distances_are_per_step_in_millimetres() {
        // Episode 0 picks 3 mm off and places 4 mm off at step 0; episode 1
        // is exact. Step 1 is exact in both.
        let mut off = expert();
        off[0] = act([-0.147, -0.15], [0.0, 0.004]);
        let c = by_step(&[off, expert()], &[expert(), expert()]).unwrap();
        let r = &c.rows[0];
        assert!((r.pick_mm.0 - 1.5).abs() < 1e-3 && (r.pick_mm.1 - 1.5).abs() < 1e-3, "{r:?}");
        assert!((r.place_mm.1 - 2.0).abs() < 1e-3, "{r:?}");
        assert_eq!(c.rows[1].pick_mm, (0.0, 0.0));
        assert!(c.out_of_order.is_empty(), "3 mm off is not out of order");
    }

    #[test]
    fn swapped_steps_are_out_of_order_and_a_wide_miss_is_not() {
        // The two steps swapped.
        let swapped = vec![expert()[1], expert()[0]];
        // A pick 50 mm off its own corner and far from the other one; a
        // pick 300 mm from its own and 250 from the other one's.
        let mut miss = expert();
        miss[0] = act([-0.10, -0.15], [0.0, 0.0]);
        let mut wide = expert();
        wide[1] = act([-0.15, 0.10], [0.0, 0.0]);
        let c = by_step(&[expert(), swapped, miss, wide], &[expert(), expert(), expert(), expert()]).unwrap();
        let found: Vec<(usize, usize, usize)> =
            c.out_of_order.iter().map(|o| (o.episode, o.step, o.expert_step)).collect();
        assert_eq!(found, vec![(1, 0, 1), (1, 1, 0)]);
        let o = &c.out_of_order[0];
        assert!(o.other_mm < 1e-6 && (o.own_mm - 424.26).abs() < 0.01, "{o:?}");
        assert_eq!(c.rows.iter().map(|r| r.out_of_order).collect::<Vec<_>>(), vec![1, 1]);
    }

    #[test]
    fn a_place_leaning_toward_the_other_steps_places_pulls() {
        // The expert places 20 mm left of the centre, then 20 mm right of it.
        let x = vec![act([-0.15, 0.0], [-0.02, 0.0]), act([0.15, 0.0], [0.02, 0.0])];
        // Step 0 lands 2 mm toward step 1's place and 3 mm across; step 1
        // lands 1 mm away from step 0's.
        let p = vec![act([-0.15, 0.0], [-0.018, 0.003]), act([0.15, 0.0], [0.021, 0.0])];
        let c = by_step(&[p], &[x]).unwrap();
        let pulls: Vec<f64> = c.rows.iter().map(|r| r.place_pull_mm.unwrap()).collect();
        assert!((pulls[0] - 2.0).abs() < 1e-3 && (pulls[1] + 1.0).abs() < 1e-3, "{pulls:?}");
        // Where every step places at one spot, there is nothing to lean toward.
        let c = by_step(&[expert()], &[expert()]).unwrap();
        assert!(c.rows.iter().all(|r| r.place_pull_mm.is_none()));
    }

    #[test]
    fn a_short_episode_counts_only_its_steps() {
        let c = by_step(&[expert()[..1].to_vec(), expert()], &[expert(), expert()]).unwrap();
        assert_eq!(c.rows.iter().map(|r| r.episodes).collect::<Vec<_>>(), vec![2, 1]);
    }

    #[test]
    fn mismatched_or_empty_lists_are_refused() {
        let e = by_step(&[expert()], &[expert(), expert()]).unwrap_err().to_string();
        assert!(e.contains("1 episodes against the expert's 2"), "{e}");
        assert!(by_step(&[], &[]).unwrap_err().to_string().contains("no episodes"));
    }
}
