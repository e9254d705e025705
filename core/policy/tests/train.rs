//! The trainer: samples as SPEC section 6 cuts them, augmentation that
//! moves labels with the image, a tiny model that overfits, checkpoints
//! that load bit-identically and resume exactly.

use std::collections::HashMap;

use candle_core::{Device, Tensor};
use foldsformer_policy::train::augment::{Motion, gaussian};
use foldsformer_policy::train::checkpoint::{from_safetensors, model_from};
use foldsformer_policy::train::samples::{cut_samples, split_by_trajectory};
use foldsformer_policy::train::{
    ExpertDemo, Label, ModelSpec, Outcome, Preset, Subgoals, TrainConfig, TrainHooks, TrainState, TrainTrajectory,
    Trainer, TrainingSet,
};
use foldsformer_policy::{PolicyError, Variant};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const N: usize = 32;

/// A tiny network at 32 px with 4 px patches (8 x 8 tokens). The decoder
/// is linear, so its heatmap is a smooth interpolation of one logit per
/// token: placing a peak inside a token takes finely balanced logits, and
/// a test of the trainer wants tokens small enough to be quick about it.
fn tiny_config(variant: Variant) -> TrainConfig {
    TrainConfig {
        seed: 7,
        epochs: 1,
        batch: 4,
        threads: 1,
        checkpoint_every: 1000,
        model: ModelSpec {
            preset: Preset::Cpu,
            variant,
            img_px: Some(N),
            patch_px: Some(4),
            dim: Some(32),
            blocks: Some(2),
            heads: Some(4),
            mlp_hidden: Some(64),
            decoder_channels: Some(vec![16, 8]),
        },
        ..TrainConfig::default()
    }
}

/// A frame with a bright rectangle of corners (x0, y0) .. (x1, y1).
fn rectangle(x0: usize, y0: usize, x1: usize, y1: usize) -> Vec<f32> {
    let mut f = vec![0.0; N * N];
    for v in y0..=y1 {
        for u in x0..=x1 {
            f[v * N + u] = 0.8;
        }
    }
    f
}

/// 16 one-action trajectories: a rectangle, then the empty table; the
/// pick label is the rectangle's top-left corner, the place its bottom-right.
fn rectangles() -> TrainingSet {
    let trajectories = (0..16)
        .map(|k| {
            // Corners away from the outer ring of patches, where the
            // decoder's clamped upsampling makes the heatmap flat.
            let (x0, y0) = (5 + (k % 4) * 4, 5 + (k / 4) * 4);
            let (x1, y1) = (x0 + 5 + k % 3, y0 + 4 + k % 2);
            TrainTrajectory {
                name: format!("rect-{k}"),
                frames: vec![rectangle(x0, y0, x1, y1), vec![0.0; N * N]],
                labels: vec![Label { pick_px: [x0 as f32, y0 as f32], place_px: [x1 as f32, y1 as f32] }],
                subgoals: Subgoals::Pattern { frames: [0, 1, 1, 1, 1], group: "rect".into() },
            }
        })
        .collect();
    TrainingSet { img_px: N, trajectories }
}

/// A 9-observation random trajectory of noise frames.
fn random_trajectory(k: usize) -> TrainTrajectory {
    let frames = (0..9).map(|i| (0..N * N).map(|p| ((p * 31 + i * 17 + k * 7) % 97) as f32 / 97.0).collect()).collect();
    let labels =
        (0..8).map(|i| Label { pick_px: [(4 + i + k) as f32, 20.0], place_px: [28.0, (8 + 2 * i) as f32] }).collect();
    TrainTrajectory { name: format!("random-{k}"), frames, labels, subgoals: Subgoals::Windows }
}

/// Records losses; saves checkpoints in memory; stops after `stop_at` steps.
#[derive(Default)]
struct Memory {
    stop_at: Option<u64>,
    step: u64,
    saved: Option<(TrainState, Vec<u8>, Vec<u8>)>,
    epochs: Vec<(usize, Option<f32>)>,
}

impl TrainHooks for Memory {
    fn step(&mut self, r: &foldsformer_policy::train::StepReport) {
        self.step = r.step;
    }
    fn epoch(&mut self, r: &foldsformer_policy::train::EpochRecord) {
        self.epochs.push((r.epoch, r.val_loss));
    }
    fn save(&mut self, t: &Trainer) -> Result<(), PolicyError> {
        let w = t.weights_bytes()?;
        self.saved = Some((t.state_for(&w), w, t.optimizer_bytes()?));
        Ok(())
    }
    fn stop(&mut self) -> bool {
        self.stop_at.is_some_and(|s| self.step >= s)
    }
}

fn argmax(v: &[f32]) -> [f32; 2] {
    let k = v.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).map(|(k, _)| k).unwrap();
    [(k % N) as f32, (k / N) as f32]
}

#[test]
fn samples_are_cut_as_the_paper_says() {
    let set = TrainingSet { img_px: N, trajectories: vec![random_trajectory(0)] };
    let s = cut_samples(&set, &[0], ExpertDemo::Same, 0);
    assert_eq!(s.len(), 20, "5 windows x 4 observations");
    // The last window is o_4 .. o_8; its samples are o_4 .. o_7.
    let last: Vec<u16> = s[16..].iter().map(|s| s.obs).collect();
    assert_eq!(last, vec![4, 5, 6, 7]);
    assert!(s.iter().all(|s| s.goals[0] <= s.obs && s.obs < s.goals[4] && s.action == s.obs));
    // Double Triangle's padded pattern: 2 samples, the demonstration [0,1,1,2,2].
    let mut t = random_trajectory(1);
    t.frames.truncate(3);
    t.labels.truncate(2);
    t.subgoals = Subgoals::Pattern { frames: [0, 1, 1, 2, 2], group: "double-triangle".into() };
    let set = TrainingSet { img_px: N, trajectories: vec![t] };
    let s = cut_samples(&set, &[0], ExpertDemo::Same, 0);
    assert_eq!(s.len(), 2);
    assert_eq!(s[1].goals, [0, 1, 1, 2, 2]);
    assert_eq!((s[1].obs, s[1].next_goal), (1, 2));
}

/// On-policy trajectories (DAgger) borrow an expert trajectory's sub-goal
/// frames for every sample, in both `expert_demo` modes; they never lend
/// their own, and without an expert trajectory of their task beside them
/// they give no samples.
#[test]
fn on_policy_samples_borrow_an_experts_frames() {
    let pattern = |k: usize, group: &str, borrowed: bool| {
        let mut t = random_trajectory(k);
        t.frames.truncate(3);
        t.labels.truncate(2);
        let (frames, group) = ([0, 1, 1, 2, 2], group.to_string());
        t.subgoals = if borrowed { Subgoals::Borrowed { frames, group } } else { Subgoals::Pattern { frames, group } };
        t
    };
    let trajectories = vec![
        pattern(0, "double-triangle", false),
        pattern(1, "double-triangle", false),
        pattern(2, "double-triangle", true),
        pattern(3, "double-triangle", true),
        pattern(4, "other-task", true),
    ];
    let set = TrainingSet { img_px: N, trajectories };
    set.validate().unwrap();
    for demo in [ExpertDemo::Same, ExpertDemo::Other] {
        let s = cut_samples(&set, &[0, 1, 2, 3, 4], demo, 5);
        // 2 samples for each of the four double-triangle trajectories; the
        // other task's has no expert to borrow from.
        assert_eq!(s.len(), 8, "{demo:?}");
        for x in &s {
            if x.traj >= 2 {
                assert!(x.goal_traj < 2, "{demo:?}: on-policy {} borrowed from {}", x.traj, x.goal_traj);
            } else if demo == ExpertDemo::Same {
                assert_eq!(x.goal_traj, x.traj);
            } else {
                assert!(
                    x.goal_traj < 2 && x.goal_traj != x.traj,
                    "{demo:?}: expert {} lent by {}",
                    x.traj,
                    x.goal_traj
                );
            }
        }
        // Both experts lend (the draw is per sample).
        let lenders: std::collections::HashSet<u32> = s.iter().filter(|x| x.traj >= 2).map(|x| x.goal_traj).collect();
        assert_eq!(lenders.len(), 2, "{demo:?}: {lenders:?}");
    }
    // Within a split holding no expert of the task, on-policy trajectories give nothing.
    assert!(cut_samples(&set, &[2, 3], ExpertDemo::Other, 5).is_empty());
}

#[test]
fn the_split_is_by_trajectory() {
    let (train, val) = split_by_trajectory(50, 0.1, 3);
    assert_eq!((train.len(), val.len()), (45, 5));
    assert!(train.iter().all(|t| !val.contains(t)));
    assert_eq!(split_by_trajectory(50, 0.1, 3), (train, val), "seeded");
    let set = TrainingSet { img_px: N, trajectories: (0..10).map(random_trajectory).collect() };
    let mut cfg = tiny_config(Variant::Full);
    cfg.data.val_fraction = 0.2;
    let trainer = Trainer::new(&cfg, &set, &[], None, &Device::Cpu).unwrap();
    let (tr, va) = trainer.samples();
    assert_eq!((tr.len(), va.len()), (160, 40));
    assert!(tr.iter().all(|a| va.iter().all(|b| a.traj != b.traj)), "no trajectory on both sides");
}

#[test]
fn augmentation_moves_the_labels_with_the_image() {
    for (deg, shift, scale) in
        [(5.0, [3.0, -2.0], 1.0), (-4.0, [-5.0, 5.0], 1.0), (0.0, [2.0, 0.0], 1.0), (20.0, [1.0, 0.0], 1.2)]
    {
        let m = Motion { deg, shift, scale };
        let p = [12.0, 21.0];
        let mut frame = vec![0.0; N * N];
        frame[21 * N + 12] = 1.0;
        let moved = m.label(&Label { pick_px: p, place_px: p }, N).pick_px;
        let peak = argmax(&m.warp(&frame, N));
        assert!((peak[0] - moved[0]).abs() <= 1.0 && (peak[1] - moved[1]).abs() <= 1.0, "{m:?}: {peak:?} vs {moved:?}");
    }
    let g = gaussian([10.0, 25.0], 1.5, N);
    assert_eq!(argmax(&g), [10.0, 25.0]);
    assert!((g[25 * N + 10] - 1.0).abs() < 1e-6);
}

/// A motion `about` a pixel leaves that pixel where it is, at any
/// resolution it is `resized` to.
#[test]
fn a_turn_and_zoom_about_a_pixel_keeps_it() {
    let m = Motion::about([10.0, 22.0], 75.0, 1.3, N);
    let kept = m.apply([10.0, 22.0], N);
    assert!((kept[0] - 10.0).abs() < 1e-4 && (kept[1] - 22.0).abs() < 1e-4, "{kept:?}");
    let other = m.apply([12.0, 22.0], N);
    assert!(((other[0] - 10.0).hypot(other[1] - 22.0) - 2.6).abs() < 1e-4, "lengths grow by the zoom: {other:?}");
    // The same pivot at twice the pixels (its centre at 2 p + 0.5).
    let big = m.resized(N, 2 * N).apply([20.5, 44.5], 2 * N);
    assert!((big[0] - 20.5).abs() < 1e-3 && (big[1] - 44.5).abs() < 1e-3, "{big:?}");
}

/// `pull_back` brings a map of the moved frame back where the frame was:
/// a blob warped and pulled back peaks where it started.
#[test]
fn pulling_back_undoes_the_motion() {
    let blob = gaussian([14.0, 19.0], 2.0, N);
    let zooms =
        [Motion { deg: 30.0, shift: [1.0, 0.0], scale: 1.2 }, Motion { deg: -70.0, shift: [0.0, 2.0], scale: 0.85 }];
    let rigid = [
        Motion { deg: 4.0, shift: [2.0, 0.0], scale: 1.0 },
        Motion { deg: -2.0, shift: [0.0, -2.0], scale: 1.0 },
        Motion::IDENTITY,
    ];
    for m in rigid.into_iter().chain(zooms) {
        let moved = m.warp(&blob, N);
        if m != Motion::IDENTITY {
            assert_ne!(argmax(&moved), [14.0, 19.0], "{m:?} moves the blob");
        }
        let back = m.pull_back(&moved, N);
        assert_eq!(argmax(&back), [14.0, 19.0], "{m:?}");
        assert!((back[19 * N + 14] - 1.0).abs() < 0.1, "{m:?}: the peak keeps its height");
    }
}

#[test]
fn a_tiny_model_overfits_rectangles() {
    let set = rectangles();
    let mut cfg = tiny_config(Variant::Full);
    cfg.epochs = 200;
    cfg.optimizer.lr = 3e-3;
    cfg.data.val_fraction = 0.0;
    cfg.data.rotate_deg = 0;
    cfg.data.shift_px_at_224 = 0;
    let mut trainer = Trainer::new(&cfg, &set, &[], None, &Device::Cpu).unwrap();
    let mut hooks = Memory::default();
    assert_eq!(trainer.run(&mut hooks).unwrap(), Outcome::Complete);
    let h = &trainer.state().history;
    let first = h[..4].iter().map(|r| r.loss).sum::<f32>() / 4.0;
    let last = h[h.len() - 4..].iter().map(|r| r.loss).sum::<f32>() / 4.0;
    assert!(last * 10.0 <= first, "loss fell from {first} to {last}, less than 10 times");
    // The argmax of both heads lands within 2 px of the labels.
    let model = trainer.model();
    let mut worst = 0.0f32;
    for t in &set.trajectories {
        let mut input = t.frames[0].clone();
        for k in [1, 1, 1, 1, 1] {
            input.extend_from_slice(&t.frames[k]);
        }
        let x = Tensor::from_vec(input, (1, 6, N, N), &Device::Cpu).unwrap();
        let out = model.forward(&x, false).unwrap();
        for (logits, want) in [(&out.pick_logits, t.labels[0].pick_px), (&out.place_logits, t.labels[0].place_px)] {
            let got = argmax(&logits.flatten_all().unwrap().to_vec1::<f32>().unwrap());
            worst = worst.max((got[0] - want[0]).abs().max((got[1] - want[1]).abs()));
        }
    }
    assert!(worst <= 2.0, "an argmax is {worst} px from its label");
}

#[test]
fn save_then_load_gives_bit_identical_outputs() {
    let set = TrainingSet { img_px: N, trajectories: (0..4).map(random_trajectory).collect() };
    for variant in [Variant::Full, Variant::NoTimeAttn, Variant::GoalConditioned] {
        let cfg = tiny_config(variant);
        let mut trainer = Trainer::new(&cfg, &set, &[], None, &Device::Cpu).unwrap();
        trainer.run(&mut Memory { stop_at: Some(3), ..Memory::default() }).unwrap();
        let bytes = trainer.weights_bytes().unwrap();
        let net = cfg.network().unwrap();
        let loaded = model_from(&net, &from_safetensors(&bytes, "test").unwrap(), "test").unwrap();
        let x = Tensor::rand(0f32, 1f32, (2, net.frames, N, N), &Device::Cpu).unwrap();
        let a = trainer.model().forward(&x, false).unwrap();
        let b = loaded.forward(&x, false).unwrap();
        let v = |t: &Tensor| t.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        assert_eq!(v(&a.pick_logits), v(&b.pick_logits), "{variant:?}");
        assert_eq!(v(&a.place_logits), v(&b.place_logits), "{variant:?}");
    }
}

#[test]
fn a_resumed_run_reproduces_the_uninterrupted_run() {
    let set = TrainingSet { img_px: N, trajectories: (0..6).map(random_trajectory).collect() };
    let mut cfg = tiny_config(Variant::Full);
    cfg.epochs = 2;
    cfg.data.val_fraction = 0.2;
    cfg.checkpoint_every = 7;
    let mut whole = Trainer::new(&cfg, &set, &[], None, &Device::Cpu).unwrap();
    let mut hw = Memory::default();
    whole.run(&mut hw).unwrap();
    let want: Vec<f32> = whole.state().history.iter().map(|r| r.loss).collect();
    assert_eq!(want.len(), 2 * 25, "2 epochs of 5 trajectories x 20 samples in batches of 4");

    // Stop mid-epoch at step 13, then continue from the saved checkpoint.
    let mut first = Trainer::new(&cfg, &set, &[], None, &Device::Cpu).unwrap();
    let mut h1 = Memory { stop_at: Some(13), ..Memory::default() };
    assert_eq!(first.run(&mut h1).unwrap(), Outcome::Stopped);
    let (state, weights, moments) = h1.saved.take().unwrap();
    assert_eq!(state.step, 13);
    drop(first);
    let (w, m): (HashMap<_, _>, HashMap<_, _>) =
        (from_safetensors(&weights, "w").unwrap(), from_safetensors(&moments, "m").unwrap());
    let mut second = Trainer::resume(&cfg, &set, &[], state, &w, &m, &Device::Cpu).unwrap();
    let mut h2 = Memory::default();
    assert_eq!(second.run(&mut h2).unwrap(), Outcome::Complete);
    let got: Vec<f32> = second.state().history.iter().map(|r| r.loss).collect();
    assert_eq!(got, want, "losses differ after resuming");
    assert_eq!(h2.epochs, hw.epochs[..].to_vec(), "validation losses differ");
    assert_eq!(second.weights_bytes().unwrap(), whole.weights_bytes().unwrap(), "final weights differ");
}

#[test]
fn resuming_with_no_more_epochs_than_done_completes_the_run() {
    // An interrupted run can have gone past the epochs it is resumed with:
    // it is then complete as it stands, and its checkpoint says so.
    let set = TrainingSet { img_px: N, trajectories: (0..6).map(random_trajectory).collect() };
    let mut cfg = tiny_config(Variant::Full);
    cfg.epochs = 3;
    cfg.data.val_fraction = 0.2;
    let mut first = Trainer::new(&cfg, &set, &[], None, &Device::Cpu).unwrap();
    let mut h1 = Memory { stop_at: Some(30), ..Memory::default() };
    assert_eq!(first.run(&mut h1).unwrap(), Outcome::Stopped);
    let (state, weights, moments) = h1.saved.take().unwrap();
    assert_eq!((state.step, state.epoch, state.complete), (30, 1, false));
    let (w, m): (HashMap<_, _>, HashMap<_, _>) =
        (from_safetensors(&weights, "w").unwrap(), from_safetensors(&moments, "m").unwrap());
    cfg.epochs = 1;
    let mut second = Trainer::resume(&cfg, &set, &[], state, &w, &m, &Device::Cpu).unwrap();
    let mut h2 = Memory::default();
    assert_eq!(second.run(&mut h2).unwrap(), Outcome::Complete);
    let (saved, _, _) = h2.saved.take().expect("the completed state is saved");
    assert!(saved.complete && saved.step == 30, "complete at step {}", saved.step);
}

#[test]
fn resume_refuses_other_data_or_settings() {
    let set = TrainingSet { img_px: N, trajectories: (0..4).map(random_trajectory).collect() };
    let cfg = tiny_config(Variant::Full);
    let mut t = Trainer::new(&cfg, &set, &[], None, &Device::Cpu).unwrap();
    let mut h = Memory { stop_at: Some(2), ..Memory::default() };
    t.run(&mut h).unwrap();
    let (state, weights, moments) = h.saved.unwrap();
    let (w, m) = (from_safetensors(&weights, "w").unwrap(), from_safetensors(&moments, "m").unwrap());
    let other = TrainingSet { img_px: N, trajectories: (1..5).map(random_trajectory).collect() };
    let e = Trainer::resume(&cfg, &other, &[], state.clone(), &w, &m, &Device::Cpu).unwrap_err().to_string();
    assert!(e.contains("the data differs"), "{e}");
    let mut changed = cfg.clone();
    changed.optimizer.lr = 1e-3;
    let e = Trainer::resume(&changed, &set, &[], state.clone(), &w, &m, &Device::Cpu).unwrap_err().to_string();
    assert!(e.contains("configuration differs"), "{e}");
    // More epochs is allowed.
    let mut longer = cfg.clone();
    longer.epochs = 3;
    assert!(Trainer::resume(&longer, &set, &[], state, &w, &m, &Device::Cpu).is_ok());
    // Weights of another shape: a clear error naming the tensor.
    let mut bigger = cfg.clone();
    bigger.model.dim = Some(64);
    let e =
        Trainer::new(&bigger, &set, &[], Some((&w, "small.safetensors".into())), &Device::Cpu).unwrap_err().to_string();
    assert!(e.contains("small.safetensors") && e.contains("another preset"), "{e}");
}

#[test]
fn the_config_reads_toml_with_defaults_and_clear_errors() {
    let cfg = TrainConfig::from_toml("epochs = 3\n[model]\npreset = \"paper\"\nvariant = \"no-time-attn\"\n", "a.toml")
        .unwrap();
    assert_eq!(cfg.epochs, 3);
    assert_eq!(cfg.batch, 8);
    assert_eq!(cfg.optimizer.lr, 1e-4);
    let net = cfg.network().unwrap();
    assert_eq!((net.img_px, net.dim, net.variant), (224, 256, Variant::NoTimeAttn));
    let back = TrainConfig::from_toml(&cfg.to_toml(), "b.toml").unwrap();
    assert_eq!(back, cfg, "TOML round trip");
    let e = TrainConfig::from_toml("epoch = 3\n", "c.toml").unwrap_err().to_string();
    assert!(e.contains("c.toml") && e.contains("epoch"), "{e}");
    let e = TrainConfig::from_toml("batch = 0\n", "d.toml").unwrap_err().to_string();
    assert!(e.contains("batch"), "{e}");
    let e = TrainConfig::from_toml("[model]\nheads = 7\n", "e.toml").unwrap_err().to_string();
    assert!(e.contains("heads"), "{e}");
}

#[test]
fn the_whole_networks_gradient_matches_finite_differences() {
    use candle_core::{DType, Var};
    use candle_nn::{VarBuilder, VarMap};
    use foldsformer_policy::train::adam::bce_with_logits;
    // A tiny network in f64, every variant; a few entries of every parameter.
    for variant in [Variant::Full, Variant::NoTimeAttn, Variant::GoalConditioned] {
        let mut cfg = tiny_config(variant).network().unwrap();
        cfg.img_px = 32;
        cfg.dim = 8;
        cfg.heads = 2;
        cfg.mlp_hidden = 16;
        cfg.blocks = 1;
        let init = foldsformer_policy::init::init_varmap(&cfg, 3, &Device::Cpu).unwrap();
        let varmap = VarMap::new();
        {
            let src = init.data().lock().unwrap();
            let mut dst = varmap.data().lock().unwrap();
            for (k, v) in src.iter() {
                // Larger values than the 0.02 initialisation, so every path carries signal.
                let t = (v.as_tensor().to_dtype(DType::F64).unwrap() * 20.0).unwrap();
                let t =
                    if k.ends_with("bias") || k.contains("norm") { (t.ones_like().unwrap() * 0.3).unwrap() } else { t };
                dst.insert(k.clone(), Var::from_tensor(&t).unwrap());
            }
        }
        let model =
            foldsformer_policy::Foldsformer::new(&cfg, VarBuilder::from_varmap(&varmap, DType::F64, &Device::Cpu))
                .unwrap();
        // Seeded inputs: the same check on every run.
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let mut uniform = |shape: (usize, usize, usize, usize)| {
            let n = shape.0 * shape.1 * shape.2 * shape.3;
            Tensor::from_vec((0..n).map(|_| rng.random::<f64>()).collect::<Vec<_>>(), shape, &Device::Cpu).unwrap()
        };
        let x = uniform((2, cfg.frames, 32, 32));
        let target = uniform((2, 1, 32, 32));
        let loss = || {
            let out = model.forward(&x, false).unwrap();
            (bce_with_logits(&out.pick_logits, &target).unwrap() + bce_with_logits(&out.place_logits, &target).unwrap())
                .unwrap()
        };
        let grads = loss().backward().unwrap();
        let data = varmap.data().lock().unwrap();
        let mut names: Vec<&String> = data.keys().collect();
        names.sort();
        let grad_of = |name: &String| -> Vec<f64> {
            grads.get(data[name].as_tensor()).unwrap().flatten_all().unwrap().to_vec1().unwrap()
        };
        // candle's GELU derivative rounds 1/sqrt(2 pi) to 0.398942 (backprop.rs), a relative
        // error of 7e-7 in one term. Where an entry's gradient is a small difference of large
        // terms, that shows as an absolute error of a few 1e-8 of the parameter's largest
        // gradient entry, so the floor scales with it; a wrong backward is off by far more.
        let mut worst = 0f64;
        for name in names {
            let var = &data[name];
            let g = grad_of(name);
            let floor = 1e-6 + 5e-7 * g.iter().fold(0f64, |m, g| m.max(g.abs()));
            let base: Vec<f64> = var.as_tensor().flatten_all().unwrap().to_vec1().unwrap();
            for k in [0, base.len() / 2, base.len() - 1] {
                let h = 1e-5;
                let at = |delta: f64| {
                    let mut v = base.clone();
                    v[k] += delta;
                    var.set(&Tensor::from_vec(v, var.as_tensor().dims(), &Device::Cpu).unwrap()).unwrap();
                    let l: f64 = loss().to_scalar().unwrap();
                    l
                };
                let fd = (at(h) - at(-h)) / (2.0 * h);
                at(0.0);
                let tol = floor + 1e-4 * fd.abs().max(g[k].abs());
                worst = worst.max((fd - g[k]).abs() / tol);
                assert!(
                    (fd - g[k]).abs() <= tol,
                    "{variant:?} {name}[{k}]: backward {} vs finite difference {fd} (tolerance {tol:.2e})",
                    g[k]
                );
            }
        }
        eprintln!("{variant:?}: worst |fd - backward| / tolerance = {worst:.3}");
    }
}

/// The training configuration beside each shipped model (`train.toml`,
/// the one it was run with) parses and validates, so that a researcher can
/// rerun it; the recipes beside them are checked by `app/tests/recipe.rs`.
#[test]
fn every_shipped_training_configuration_parses() {
    let demos = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../demos");
    for folder in ["model", "ablations/goal-conditioned", "ablations/no-time-attn"] {
        let path = demos.join(folder).join("train.toml");
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let config = TrainConfig::from_toml(&text, &path.display().to_string()).unwrap_or_else(|e| panic!("{e}"));
        config.network().expect("a network the configuration resolves to");
    }
}
