//! Dataset folders as training data: every episode's depth frames
//! preprocessed to the network's resolution (the one `Preprocess` of the
//! policy crate), its actions as pixel labels at that resolution, and its
//! demonstrations cut as SPEC section 6 says (windows for random episodes,
//! the task's padded frames for expert ones; on-policy episodes borrow an
//! expert episode's frames).

use std::path::Path;

use foldsformer_policy::Preprocess;
use foldsformer_policy::train::{Label, Subgoals, TrainTrajectory, TrainingSet};

use crate::dataset::{EpisodeData, dataset_episodes, read_episode};
use crate::error::RecordError;

/// A pixel of a `src`-px image at `dst` px (pixel centres kept).
pub fn rescale_px(p: [f32; 2], src: usize, dst: usize) -> [f32; 2] {
    let s = dst as f32 / src as f32;
    p.map(|c| (c + 0.5) * s - 0.5)
}

/// One episode as a training trajectory at `img_px`.
pub fn episode_trajectory(ep: &EpisodeData, name: &str, img_px: usize) -> Result<TrainTrajectory, RecordError> {
    let src = ep.header.width_px as usize;
    let pre = Preprocess::default();
    let frames = ep
        .depth_m
        .iter()
        .map(|d| pre.frame(d, src, img_px))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| RecordError::invalid(name, e.to_string()))?;
    let labels = ep
        .header
        .actions
        .iter()
        .map(|a| Label { pick_px: rescale_px(a.pick_px, src, img_px), place_px: rescale_px(a.place_px, src, img_px) })
        .collect();
    let subgoals = match (ep.header.task, ep.header.kind.as_str()) {
        (None, _) => Subgoals::Windows,
        // Its observations are a policy's, not sub-goals: it borrows an expert episode's.
        (Some(task), "on-policy") => {
            Subgoals::Borrowed { frames: task.subgoal_frames(), group: task.name().to_string() }
        }
        (Some(task), _) => Subgoals::Pattern { frames: task.subgoal_frames(), group: task.name().to_string() },
    };
    Ok(TrainTrajectory { name: name.to_string(), frames, labels, subgoals })
}

/// Every episode of the dataset folders `dirs`, at `img_px`; `on_read`
/// hears of each one read (for progress).
pub fn load_training_set(
    dirs: &[&Path],
    img_px: usize,
    on_read: &dyn Fn(usize, usize),
) -> Result<TrainingSet, RecordError> {
    let mut files = Vec::new();
    for dir in dirs {
        files.extend(dataset_episodes(dir)?);
    }
    let mut trajectories = Vec::with_capacity(files.len());
    for (k, path) in files.iter().enumerate() {
        let ep = read_episode(path)?;
        trajectories.push(episode_trajectory(&ep, &path.display().to_string(), img_px)?);
        on_read(k + 1, files.len());
    }
    Ok(TrainingSet { img_px, trajectories })
}
