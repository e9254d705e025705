//! The training loop: batches of samples with the augmented observation and
//! Gaussian targets, pick + place BCE, Adam; validation each epoch;
//! checkpoints through `TrainHooks`, and an exact resume.

use std::collections::HashMap;
use std::time::Instant;

use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use rand::seq::SliceRandom;

use crate::config::{FoldsformerConfig, Variant};
use crate::error::{Context, PolicyError};
use crate::init::init_varmap;
use crate::model::Foldsformer;
use crate::train::adam::{Adam, bce_with_logits};
use crate::train::augment::{Motion, gaussian, scaled};
use crate::train::checkpoint::{
    DataFingerprint, EpochRecord, FORMAT, Fnv1a, StepRecord, TrainState, VERSION, fnv1a, load_into, to_safetensors,
    varmap_tensors,
};
use crate::train::config::TrainConfig;
use crate::train::rng::stream;
use crate::train::samples::{SUBGOALS, Sample, TrainingSet, cut_samples, split_by_trajectory};

/// Stream tags.
const ORDER: u64 = 0x004f_5244_4552;
const AUGMENT: u64 = 0x4155_474d;

/// One step, for progress displays.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// Optimiser steps taken.
    pub step: u64,
    /// Epoch (0-based).
    pub epoch: usize,
    /// Batches of this epoch taken.
    pub batch: usize,
    /// Batches per epoch.
    pub batches: usize,
    /// This step's loss.
    pub loss: f32,
    /// Training speed of this step.
    pub samples_per_s: f64,
}

/// What the caller does around the loop: show progress, write checkpoints, stop.
pub trait TrainHooks {
    /// After every optimiser step.
    fn step(&mut self, _report: &StepReport) {}
    /// After every epoch's validation.
    fn epoch(&mut self, _record: &EpochRecord) {}
    /// A checkpoint is due: write it (`Trainer::state`, `weights_bytes`, `optimizer_bytes`).
    fn save(&mut self, trainer: &Trainer) -> Result<(), PolicyError>;
    /// Asked after every step: stop now (a checkpoint is saved first)?
    fn stop(&mut self) -> bool {
        false
    }
}

/// How a `run` ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Every epoch is done.
    Complete,
    /// `TrainHooks::stop` asked to stop; the last checkpoint continues it.
    Stopped,
}

/// A training run in memory.
pub struct Trainer<'a> {
    set: &'a TrainingSet,
    net: FoldsformerConfig,
    varmap: VarMap,
    model: Foldsformer,
    adam: Adam,
    train: Vec<Sample>,
    val: Vec<Sample>,
    state: TrainState,
    device: Device,
}

impl std::fmt::Debug for Trainer<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Trainer").field("state", &self.state.step).finish_non_exhaustive()
    }
}

/// The data's fingerprint under `cfg`.
fn fingerprint(set: &TrainingSet, train: &[Sample], val: &[Sample], sources: &[String]) -> DataFingerprint {
    let mut h = Fnv1a::default();
    for t in &set.trajectories {
        for f in &t.frames {
            for v in f {
                h.update(&v.to_le_bytes());
            }
        }
        for l in &t.labels {
            for v in l.pick_px.iter().chain(&l.place_px) {
                h.update(&v.to_le_bytes());
            }
        }
    }
    DataFingerprint {
        trajectories: set.trajectories.len(),
        train_samples: train.len(),
        val_samples: val.len(),
        digest: h.hex(),
        sources: sources.to_vec(),
    }
}

impl<'a> Trainer<'a> {
    /// A new run on `set`, computing on `device`: weights from the seed,
    /// or from `init` (named tensors, with the name of where they came from).
    /// The seed gives the same initial weights on every device.
    pub fn new(
        cfg: &TrainConfig,
        set: &'a TrainingSet,
        sources: &[String],
        init: Option<(&HashMap<String, Tensor>, String)>,
        device: &Device,
    ) -> Result<Self, PolicyError> {
        cfg.validate()?;
        let net = cfg.network()?;
        if set.img_px != net.img_px {
            return Err(PolicyError::Input(format!(
                "the data is at {} px, the network takes {} px: preprocess it to the network's resolution",
                set.img_px, net.img_px
            )));
        }
        if net.variant != Variant::GoalConditioned && net.frames != SUBGOALS + 1 {
            return Err(PolicyError::Input(format!(
                "the network takes {} frames; training samples have the observation and {SUBGOALS} sub-goals",
                net.frames
            )));
        }
        set.validate()?;
        let (train_ids, val_ids) = split_by_trajectory(set.trajectories.len(), cfg.data.val_fraction, cfg.seed);
        let train = cut_samples(set, &train_ids, cfg.data.expert_demo, cfg.seed);
        let val = cut_samples(set, &val_ids, cfg.data.expert_demo, cfg.seed);
        if train.is_empty() {
            return Err(PolicyError::Input("the training trajectories give no samples".into()));
        }
        let varmap = init_varmap(&net, cfg.seed, device)?;
        let init_name = match init {
            Some((weights, origin)) => {
                load_into(&varmap, &net, weights, &origin)?;
                Some(origin)
            }
            None => None,
        };
        let model = Foldsformer::new(&net, VarBuilder::from_varmap(&varmap, DType::F32, device))?;
        let vars = {
            let data = varmap.data().lock().map_err(|_| PolicyError::Input("the parameter map is poisoned".into()))?;
            data.iter().map(|(k, v)| (k.clone(), v.clone())).collect()
        };
        let adam = Adam::new(cfg.optimizer, vars)?;
        let state = TrainState {
            format: FORMAT.into(),
            version: VERSION,
            config: cfg.clone(),
            network: net.clone(),
            data: fingerprint(set, &train, &val, sources),
            init: init_name,
            epoch: 0,
            batch_in_epoch: 0,
            step: 0,
            order: Vec::new(),
            history: Vec::new(),
            epochs: Vec::new(),
            complete: false,
            seconds: 0.0,
            weights_digest: String::new(),
            averaged_from: Vec::new(),
        };
        Ok(Self { set, net, varmap, model, adam, train, val, state, device: device.clone() })
    }

    /// Continues the run saved as `state`, `weights` and `moments` on the
    /// same data, computing on `device` (which may differ from the one the
    /// run began on). `cfg` may only raise `epochs` or change `threads`.
    pub fn resume(
        cfg: &TrainConfig,
        set: &'a TrainingSet,
        sources: &[String],
        state: TrainState,
        weights: &HashMap<String, Tensor>,
        moments: &HashMap<String, Tensor>,
        device: &Device,
    ) -> Result<Self, PolicyError> {
        if state.format != FORMAT || state.version != VERSION {
            return Err(PolicyError::Input(format!(
                "a checkpoint of format {} v{}, this program reads {FORMAT} v{VERSION}",
                state.format, state.version
            )));
        }
        let mut same = cfg.clone();
        same.epochs = state.config.epochs;
        same.threads = state.config.threads;
        if same != state.config {
            return Err(PolicyError::Input(
                "the configuration differs from the checkpoint's (only epochs and threads may change on --resume): \
                 use the train.toml of the run folder, or start a new run"
                    .into(),
            ));
        }
        let mut t = Self::new(cfg, set, sources, None, device)?;
        if t.state.data.digest != state.data.digest || t.state.data.trajectories != state.data.trajectories {
            return Err(PolicyError::Input(format!(
                "the data differs from the data the run was trained on ({} trajectories, digest {}; now {}, {}): \
                 resume with the same --data folders",
                state.data.trajectories, state.data.digest, t.state.data.trajectories, t.state.data.digest
            )));
        }
        load_into(&t.varmap, &t.net, weights, "the checkpoint's weights")?;
        t.adam.restore(moments, state.step)?;
        let mut state = state;
        state.config.epochs = cfg.epochs;
        state.config.threads = cfg.threads;
        if state.epoch < cfg.epochs {
            state.complete = false;
        }
        t.state = state;
        Ok(t)
    }

    /// The run's state (as the next checkpoint will store it).
    pub fn state(&self) -> &TrainState {
        &self.state
    }

    /// The network being trained.
    pub fn model(&self) -> &Foldsformer {
        &self.model
    }

    /// Samples left out because their label lies outside the image.
    pub fn samples_outside(&self) -> usize {
        let all: Vec<u32> = (0..self.set.trajectories.len() as u32).collect();
        crate::train::samples::count_outside(self.set, &all, self.state.config.data.expert_demo, self.state.config.seed)
    }

    /// Training and validation samples.
    pub fn samples(&self) -> (&[Sample], &[Sample]) {
        (&self.train, &self.val)
    }

    /// The weights as safetensors bytes.
    pub fn weights_bytes(&self) -> Result<Vec<u8>, PolicyError> {
        to_safetensors(&varmap_tensors(&self.varmap)?)
    }

    /// The optimiser moments as safetensors bytes.
    pub fn optimizer_bytes(&self) -> Result<Vec<u8>, PolicyError> {
        to_safetensors(&self.adam.moments())
    }

    /// The state with `weights_digest` set for `weights` (what to write beside them).
    pub fn state_for(&self, weights: &[u8]) -> TrainState {
        let mut s = self.state.clone();
        s.weights_digest = fnv1a(&[weights]);
        s
    }

    fn batches_per_epoch(&self) -> usize {
        self.train.len().div_ceil(self.state.config.batch)
    }

    /// The network input and targets for `samples`; `motions` moves each observation.
    fn batch(&self, samples: &[Sample], motions: &[Motion]) -> Result<(Tensor, Tensor, Tensor), PolicyError> {
        let n = self.net.img_px;
        let f = self.net.frames;
        let sigma = scaled(self.state.config.data.sigma_px_at_224, n) as f32;
        let mut input = Vec::with_capacity(samples.len() * f * n * n);
        let (mut pick, mut place) = (Vec::new(), Vec::new());
        for (s, m) in samples.iter().zip(motions) {
            let t = &self.set.trajectories[s.traj as usize];
            let g = &self.set.trajectories[s.goal_traj as usize];
            input.extend(m.warp(&t.frames[s.obs as usize], n));
            if self.net.variant == Variant::GoalConditioned {
                input.extend_from_slice(&g.frames[s.next_goal as usize]);
            } else {
                for k in s.goals {
                    input.extend_from_slice(&g.frames[k as usize]);
                }
            }
            let label = m.label(&t.labels[s.action as usize], n);
            pick.extend(gaussian(label.pick_px, sigma, n));
            place.extend(gaussian(label.place_px, sigma, n));
        }
        let b = samples.len();
        let dev = &self.device;
        Ok((
            Tensor::from_vec(input, (b, f, n, n), dev).ctx("batch input")?,
            Tensor::from_vec(pick, (b, 1, n, n), dev).ctx("batch targets")?,
            Tensor::from_vec(place, (b, 1, n, n), dev).ctx("batch targets")?,
        ))
    }

    /// Pick + place loss of a batch.
    fn loss(&self, input: &Tensor, pick: &Tensor, place: &Tensor) -> Result<Tensor, PolicyError> {
        let out = self.model.forward(input, false)?;
        (bce_with_logits(&out.pick_logits, pick)? + bce_with_logits(&out.place_logits, place)?).ctx("loss")
    }

    /// Mean validation loss (no augmentation), weighted by batch size.
    pub fn validation_loss(&self) -> Result<Option<f32>, PolicyError> {
        if self.val.is_empty() {
            return Ok(None);
        }
        let mut sum = 0.0f64;
        for chunk in self.val.chunks(self.state.config.batch) {
            let (x, p, q) = self.batch(chunk, &vec![Motion::IDENTITY; chunk.len()])?;
            let l: f32 = self.loss(&x, &p, &q)?.to_scalar().ctx("loss")?;
            sum += f64::from(l) * chunk.len() as f64;
        }
        Ok(Some((sum / self.val.len() as f64) as f32))
    }

    /// The order of the training samples in `epoch`.
    fn epoch_order(&self, epoch: usize) -> Vec<u32> {
        let mut order: Vec<u32> = (0..self.train.len() as u32).collect();
        order.shuffle(&mut stream(self.state.config.seed, &[ORDER, epoch as u64]));
        order
    }

    /// Trains until every epoch is done or `hooks.stop()`.
    pub fn run(&mut self, hooks: &mut dyn TrainHooks) -> Result<Outcome, PolicyError> {
        let cfg = self.state.config.clone();
        let n = self.net.img_px;
        let max_shift = scaled(f64::from(cfg.data.shift_px_at_224), n).round() as u32;
        let batches = self.batches_per_epoch();
        if self.state.epoch >= cfg.epochs && !self.state.complete {
            // Resumed with no more epochs than the run has done (an interrupted
            // run may have gone past them): it is complete as it stands.
            self.state.complete = true;
            hooks.save(self)?;
        }
        while self.state.epoch < cfg.epochs {
            let epoch = self.state.epoch;
            if self.state.batch_in_epoch == 0 || self.state.order.len() != self.train.len() {
                self.state.order = self.epoch_order(epoch);
            }
            let epoch_start = Instant::now();
            while self.state.batch_in_epoch < batches {
                let k = self.state.batch_in_epoch;
                let t0 = Instant::now();
                let idx = &self.state.order[k * cfg.batch..((k + 1) * cfg.batch).min(self.train.len())];
                let samples: Vec<Sample> = idx.iter().map(|&i| self.train[i as usize]).collect();
                let motions: Vec<Motion> = (0..samples.len())
                    .map(|j| {
                        let mut rng = stream(cfg.seed, &[AUGMENT, epoch as u64, (k * cfg.batch + j) as u64]);
                        Motion::draw(&mut rng, cfg.data.rotate_deg, max_shift)
                    })
                    .collect();
                let (x, p, q) = self.batch(&samples, &motions)?;
                let loss = self.loss(&x, &p, &q)?;
                let value: f32 = loss.to_scalar().ctx("loss")?;
                if !value.is_finite() {
                    return Err(PolicyError::Input(format!(
                        "the loss became {value} at step {}: lower optimizer.lr or check the data",
                        self.state.step + 1
                    )));
                }
                let grads = loss.backward().ctx("backward")?;
                self.adam.update(&grads)?;
                self.state.step = self.adam.step;
                self.state.batch_in_epoch += 1;
                let secs = t0.elapsed().as_secs_f64();
                self.state.seconds += secs;
                self.state.history.push(StepRecord { step: self.state.step, epoch, loss: value });
                hooks.step(&StepReport {
                    step: self.state.step,
                    epoch,
                    batch: self.state.batch_in_epoch,
                    batches,
                    loss: value,
                    samples_per_s: samples.len() as f64 / secs.max(1e-9),
                });
                let stop = hooks.stop();
                if self.state.batch_in_epoch < batches
                    && (stop || self.state.step.is_multiple_of(cfg.checkpoint_every as u64))
                {
                    hooks.save(self)?;
                }
                if stop && self.state.batch_in_epoch < batches {
                    return Ok(Outcome::Stopped);
                }
            }
            let val_loss = self.validation_loss()?;
            let steps: Vec<f32> = self.state.history.iter().filter(|r| r.epoch == epoch).map(|r| r.loss).collect();
            let record = EpochRecord {
                epoch,
                train_loss: steps.iter().sum::<f32>() / steps.len().max(1) as f32,
                val_loss,
                seconds: epoch_start.elapsed().as_secs_f64(),
            };
            self.state.epochs.push(record);
            self.state.epoch += 1;
            self.state.batch_in_epoch = 0;
            self.state.order.clear();
            self.state.complete = self.state.epoch >= cfg.epochs;
            hooks.epoch(&record);
            hooks.save(self)?;
            if hooks.stop() && !self.state.complete {
                return Ok(Outcome::Stopped);
            }
        }
        Ok(Outcome::Complete)
    }
}
