//! The network against reference outputs of PyTorch implementations
//! (`tests/golden/`, README there): the same weights and input must give
//! the same features and logits, for the full model, NoTimeAttn and
//! goal-conditioned, against the repository's own reference
//! (`tests/python/foldsformer_ref.py`, which regenerates them from a seed)
//! and against an independent implementation's file (`tests/golden/independent/`);
//! the bilinear upsampling must match PyTorch's; the paper preset has the
//! published code's parameter count; every parameter gets a gradient.

use std::collections::HashMap;
use std::path::PathBuf;

use candle_core::{DType, Device, Tensor, Var};
use candle_nn::{VarBuilder, VarMap};
use foldsformer_policy::init::param_count;
use foldsformer_policy::upsample::upsample2x;
use foldsformer_policy::{Foldsformer, FoldsformerConfig, Variant};

/// The repository's reference file (full and NoTimeAttn).
const OURS: &str = "foldsformer_tiny.safetensors";
/// The repository's goal-conditioned reference file.
const GOAL_CONDITIONED: &str = "foldsformer_tiny_goal_conditioned.safetensors";
/// The independent implementation's file.
const INDEPENDENT: &str = "independent/foldsformer_tiny.safetensors";

fn load(file: &str) -> HashMap<String, Tensor> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden").join(file);
    candle_core::safetensors::load(&path, &Device::Cpu)
        .unwrap_or_else(|e| panic!("the golden file {} loads: {e}", path.display()))
}

fn golden() -> HashMap<String, Tensor> {
    load(OURS)
}

fn tiny(variant: Variant) -> FoldsformerConfig {
    FoldsformerConfig {
        img_px: 64,
        patch_px: 16,
        frames: if variant == Variant::GoalConditioned { 2 } else { 6 },
        dim: 32,
        blocks: 2,
        heads: 4,
        mlp_hidden: 64,
        decoder_channels: vec![16, 16, 8, 8],
        ln_eps: 1e-5,
        variant,
    }
}

fn weights(g: &HashMap<String, Tensor>) -> HashMap<String, Tensor> {
    g.iter().filter_map(|(k, v)| k.strip_prefix("weights.").map(|k| (k.to_string(), v.clone()))).collect()
}

/// Largest absolute difference relative to the largest reference value.
fn rel_err(got: &Tensor, want: &Tensor) -> f32 {
    assert_eq!(got.dims(), want.dims());
    let g: Vec<f32> = got.flatten_all().unwrap().to_vec1().unwrap();
    let w: Vec<f32> = want.flatten_all().unwrap().to_vec1().unwrap();
    let scale = w.iter().fold(0.0f32, |m, v| m.max(v.abs())).max(1e-12);
    g.iter().zip(&w).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max) / scale
}

fn run_file(file: &str, variant: Variant) -> (foldsformer_policy::Output, HashMap<String, Tensor>) {
    let g = load(file);
    let vb = VarBuilder::from_tensors(weights(&g), DType::F32, &Device::Cpu);
    let model = Foldsformer::new(&tiny(variant), vb).expect("the golden weights fit the tiny config");
    let input = g["input"].squeeze(1).unwrap();
    (model.forward(&input, true).unwrap(), g)
}

fn run(variant: Variant) -> (foldsformer_policy::Output, HashMap<String, Tensor>) {
    run_file(OURS, variant)
}

/// Features and both logits of `file` within 1e-4 of the largest reference value.
fn matches(file: &str, variant: Variant) {
    let (out, g) = run_file(file, variant);
    for (name, got) in [
        ("output.features", &out.features),
        ("output.pick_logits", &out.pick_logits),
        ("output.place_logits", &out.place_logits),
    ] {
        let e = rel_err(got, &g[name]);
        assert!(e < 1e-4, "{file}, {name}: relative error {e}");
    }
}

#[test]
fn full_model_matches_the_reference() {
    matches(OURS, Variant::Full);
}

#[test]
fn full_model_matches_the_independent_reference() {
    matches(INDEPENDENT, Variant::Full);
    let (out, g) = run_file(INDEPENDENT, Variant::NoTimeAttn);
    let e = rel_err(&out.pick_logits, &g["output.no_time_attn.pick_logits"]);
    assert!(e < 1e-4, "independent NoTimeAttn pick: relative error {e}");
}

#[test]
fn goal_conditioned_matches_the_reference() {
    // Two frames: the observation and one sub-goal.
    assert_eq!(load(GOAL_CONDITIONED)["input"].dims(), &[2, 1, 2, 64, 64]);
    matches(GOAL_CONDITIONED, Variant::GoalConditioned);
    // The full model's weights would not fit: its time embedding has 6 rows.
    let full = load(OURS);
    let vb = VarBuilder::from_tensors(weights(&full), DType::F32, &Device::Cpu);
    assert!(Foldsformer::new(&tiny(Variant::GoalConditioned), vb).is_err());
}

#[test]
fn the_folded_decoder_equals_the_layers() {
    let g = golden();
    let vb = VarBuilder::from_tensors(weights(&g), DType::F32, &Device::Cpu);
    let model = Foldsformer::new(&tiny(Variant::Full), vb).unwrap();
    let out = model.forward(&g["input"].squeeze(1).unwrap(), false).unwrap();
    let (pick, place) = model.decode_layers(&out.features).unwrap();
    assert!(rel_err(&out.pick_logits, &pick) < 1e-5);
    assert!(rel_err(&out.place_logits, &place) < 1e-5);
}

#[test]
fn no_time_attn_matches_the_reference() {
    let (out, g) = run(Variant::NoTimeAttn);
    for (name, got) in
        [("output.no_time_attn.pick_logits", &out.pick_logits), ("output.no_time_attn.place_logits", &out.place_logits)]
    {
        let e = rel_err(got, &g[name]);
        assert!(e < 1e-4, "{name}: relative error {e}");
    }
}

#[test]
fn attention_rows_sum_to_one_and_have_the_documented_shapes() {
    let (out, _) = run(Variant::Full);
    let att = out.attention.expect("captured");
    assert_eq!(att.len(), 2);
    for a in &att {
        assert_eq!(a.space.dims(), &[2, 6, 4, 16, 16]);
        let time = a.time.as_ref().unwrap();
        assert_eq!(time.dims(), &[2, 16, 4, 5, 5]);
        let cross = a.cross.as_ref().unwrap();
        assert_eq!(cross.dims(), &[2, 16, 4, 5], "each observation patch over the 5 sub-goal frames");
        for t in [&a.space, time, cross] {
            let sums: Vec<f32> = t.sum(candle_core::D::Minus1).unwrap().flatten_all().unwrap().to_vec1().unwrap();
            assert!(sums.iter().all(|s| (s - 1.0).abs() < 1e-5), "rows sum to 1");
        }
    }
}

#[test]
fn bilinear_upsampling_matches_pytorch_and_the_formula() {
    let g = golden();
    let e = rel_err(&upsample2x(&g["upsample.input"]).unwrap(), &g["upsample.output"]);
    assert!(e < 1e-6, "upsampling: relative error {e}");
    // The formula on [0, 1, 2]: outputs sample 0, 0.25, 0.75, 1.25, 1.75, 2 (clamped ends).
    let x = Tensor::new(&[[0.0f32, 1.0, 2.0]], &Device::Cpu).unwrap().reshape((1, 1, 1, 3)).unwrap();
    let y: Vec<f32> = upsample2x(&x).unwrap().flatten_all().unwrap().to_vec1().unwrap();
    // Rows are duplicated (1 -> 2); check the first row.
    let want = [0.0, 0.25, 0.75, 1.25, 1.75, 2.0];
    for (a, b) in y[..6].iter().zip(want) {
        assert!((a - b).abs() < 1e-6, "{y:?}");
    }
}

#[test]
fn upsampling_gradient_matches_finite_differences() {
    let dev = Device::Cpu;
    let x0: Vec<f32> = (0..12).map(|k| ((k * 7) % 5) as f32 * 0.3 - 0.4).collect();
    let wts: Vec<f32> = (0..48).map(|k| ((k * 3) % 7) as f32 * 0.1 - 0.2).collect();
    let wt = Tensor::from_vec(wts, (1, 1, 6, 8), &dev).unwrap();
    let f = |x: &Tensor| upsample2x(x).unwrap().mul(&wt).unwrap().sum_all().unwrap();
    let var = Var::from_tensor(&Tensor::from_vec(x0.clone(), (1, 1, 3, 4), &dev).unwrap()).unwrap();
    let grads = f(var.as_tensor()).backward().unwrap();
    let g: Vec<f32> = grads.get(var.as_tensor()).unwrap().flatten_all().unwrap().to_vec1().unwrap();
    for k in 0..12 {
        let mut xp = x0.clone();
        xp[k] += 1e-2;
        let mut xm = x0.clone();
        xm[k] -= 1e-2;
        let fp: f32 = f(&Tensor::from_vec(xp, (1, 1, 3, 4), &dev).unwrap()).to_scalar().unwrap();
        let fm: f32 = f(&Tensor::from_vec(xm, (1, 1, 3, 4), &dev).unwrap()).to_scalar().unwrap();
        let fd = (fp - fm) / 2e-2;
        assert!((fd - g[k]).abs() < 1e-3, "input {k}: analytic {} vs finite difference {fd}", g[k]);
    }
}

#[test]
fn parameter_counts() {
    assert_eq!(param_count(&FoldsformerConfig::paper()), 11_656_194);
    assert_eq!(param_count(&tiny(Variant::Full)), 47_826, "the golden network's count");
    assert_eq!(param_count(&tiny(Variant::GoalConditioned)), 47_698, "four fewer time-embedding rows of 32");
    let gc: usize = weights(&load(GOAL_CONDITIONED)).values().map(|t| t.elem_count()).sum();
    assert_eq!(gc, 47_698);
    let g = golden();
    let stored: usize = weights(&g).values().map(|t| t.elem_count()).sum();
    assert_eq!(stored, 47_826);
}

#[test]
fn every_parameter_gets_a_finite_nonzero_gradient() {
    // The golden weights, as trainable variables (their temporal_fc is not
    // zero, so the time branch passes gradient too).
    let g = golden();
    let varmap = VarMap::new();
    {
        let mut data = varmap.data().lock().unwrap();
        for (k, v) in weights(&g) {
            data.insert(k, Var::from_tensor(&v).unwrap());
        }
    }
    let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
    let model = Foldsformer::new(&tiny(Variant::Full), vb).unwrap();
    let input = g["input"].squeeze(1).unwrap();
    let out = model.forward(&input, false).unwrap();
    let target = (out.pick_logits.zeros_like().unwrap() + 0.5).unwrap();
    let loss = (candle_nn::loss::binary_cross_entropy_with_logit(&out.pick_logits, &target).unwrap()
        + candle_nn::loss::binary_cross_entropy_with_logit(&out.place_logits, &target).unwrap())
    .unwrap();
    let grads = loss.backward().unwrap();
    let data = varmap.data().lock().unwrap();
    let mut names: Vec<&String> = data.keys().collect();
    names.sort();
    for name in names {
        let grad = grads.get(data[name].as_tensor()).unwrap_or_else(|| panic!("{name} got no gradient"));
        let v: Vec<f32> = grad.flatten_all().unwrap().to_vec1().unwrap();
        assert!(v.iter().all(|x| x.is_finite()), "{name}: non-finite gradient");
        assert!(v.iter().any(|x| *x != 0.0), "{name}: zero gradient");
    }
}
