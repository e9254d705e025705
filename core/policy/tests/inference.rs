//! Inference from depth images: shapes for every preset and variant, the
//! pick on the cloth, clear errors for bad input.

use candle_core::{DType, Device};
use candle_nn::VarBuilder;
use foldsformer_policy::inference::nearest_cloth_pixel;
use foldsformer_policy::init::init_varmap;
use foldsformer_policy::{
    Foldsformer, FoldsformerConfig, GoalCache, Motion, Preprocess, Variant, infer, infer_cached, infer_views,
    patch_views, tta_views, wide_views,
};

fn model(cfg: &FoldsformerConfig) -> Foldsformer {
    let varmap = init_varmap(cfg, 7, &Device::Cpu).unwrap();
    Foldsformer::new(cfg, VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu)).unwrap()
}

/// A flat 224 x 224 scene: a square of cloth 5 mm above the table.
fn scene() -> (Vec<f32>, Vec<bool>) {
    let mut depth = vec![0.65f32; 224 * 224];
    let mut mask = vec![false; 224 * 224];
    for v in 60..160 {
        for u in 70..170 {
            depth[v * 224 + u] = 0.645;
            mask[v * 224 + u] = true;
        }
    }
    (depth, mask)
}

#[test]
fn every_preset_and_variant_gives_heatmaps_and_a_pick_on_the_cloth() {
    let (depth, mask) = scene();
    for base in [FoldsformerConfig::cpu(), FoldsformerConfig::paper()] {
        for variant in [Variant::Full, Variant::NoTimeAttn, Variant::GoalConditioned] {
            let cfg = base.clone().with_variant(variant);
            let m = model(&cfg);
            let goals: Vec<&[f32]> = (1..cfg.frames).map(|_| depth.as_slice()).collect();
            let out = infer(&m, &depth, &goals, &mask, 224, variant == Variant::Full).unwrap();
            assert_eq!(out.pick_heatmap.len(), cfg.img_px * cfg.img_px);
            assert!(out.pick_heatmap.iter().chain(&out.place_heatmap).all(|p| (0.0..=1.0).contains(p)));
            let (u, v) = (out.pick_px[0] as usize, out.pick_px[1] as usize);
            assert!(mask[v * 224 + u], "{variant:?}: the pick {:?} lies on the cloth", out.pick_px);
            if variant == Variant::Full {
                let att = out.attention.unwrap();
                assert_eq!(att.len(), cfg.blocks);
                assert_eq!(att[0].cross.as_ref().unwrap().dims(), &[1, cfg.patches(), cfg.heads, cfg.frames - 1]);
            }
        }
    }
}

#[test]
fn preprocessing_reads_height_and_resizes() {
    let pre = Preprocess::default();
    let (depth, _) = scene();
    let x = pre.frame(&depth, 224, 112).unwrap();
    assert_eq!(x.len(), 112 * 112);
    assert_eq!(x[0], 0.0, "the table reads 0");
    assert!((x[55 * 112 + 60] - 0.1).abs() < 1e-5, "one layer 5 mm up reads 0.1");
    assert!(pre.frame(&depth, 224, 100).is_err());
    assert!(pre.frame(&depth[..10], 224, 112).is_err());
    let mut bad = depth.clone();
    bad[5] = f32::NAN;
    assert!(pre.frame(&bad, 224, 112).unwrap_err().to_string().contains("finite"));
    assert_eq!(nearest_cloth_pixel(&[false, false, true, false], 2, [0.0, 0.0]), Some([0.0, 1.0]));
}

#[test]
fn bad_input_is_refused() {
    let cfg = FoldsformerConfig::cpu();
    let m = model(&cfg);
    let (depth, mask) = scene();
    let three: Vec<&[f32]> = vec![&depth; 3];
    assert!(infer(&m, &depth, &three, &mask, 224, false).unwrap_err().to_string().contains("sub-goal"));
    let five: Vec<&[f32]> = vec![&depth; 5];
    assert!(infer(&m, &depth, &five, &mask[..100], 224, false).is_err());
    let bad = FoldsformerConfig { heads: 7, ..FoldsformerConfig::cpu() };
    assert!(init_varmap(&bad, 0, &Device::Cpu).err().is_some_and(|e| e.to_string().contains("heads")));
}

#[test]
fn cached_sub_goals_give_the_same_action_and_heatmaps_bit_for_bit() {
    let (depth, mask) = scene();
    // A second scene: the cloth moved and thicker, as after a fold.
    let mut other = vec![0.65f32; 224 * 224];
    for v in 80..150 {
        for u in 90..200 {
            other[v * 224 + u] = 0.64;
        }
    }
    for variant in [Variant::Full, Variant::NoTimeAttn, Variant::GoalConditioned] {
        let cfg = FoldsformerConfig::cpu().with_variant(variant);
        let m = model(&cfg);
        let demo_a: Vec<&[f32]> = (1..cfg.frames).map(|k| if k % 2 == 0 { &other[..] } else { &depth[..] }).collect();
        let demo_b: Vec<&[f32]> = (1..cfg.frames).map(|_| &other[..]).collect();
        let mut cache = GoalCache::new();
        for (obs, goals, capture) in
            [(&depth, &demo_a, false), (&other, &demo_a, false), (&other, &demo_a, true), (&depth, &demo_b, false)]
        {
            let want = infer(&m, obs, goals, &mask, 224, capture).unwrap();
            let got = infer_cached(&m, &mut cache, obs, goals, &mask, 224, capture).unwrap();
            assert_eq!(got.pick_heatmap, want.pick_heatmap, "{variant:?}: pick heatmap");
            assert_eq!(got.place_heatmap, want.place_heatmap, "{variant:?}: place heatmap");
            assert_eq!((got.pick_px, got.place_px), (want.pick_px, want.place_px));
            assert_eq!(got.attention.is_some(), capture);
        }
        // The demonstration matters: demo B's heatmap is not demo A's.
        let a = infer_cached(&m, &mut cache, &depth, &demo_a, &mask, 224, false).unwrap();
        let b = infer_cached(&m, &mut cache, &depth, &demo_b, &mask, 224, false).unwrap();
        assert_ne!(a.place_heatmap, b.place_heatmap, "{variant:?}: a changed demonstration changes the output");
    }
}

/// One view, the identity, is the paper's reading bit for bit; nine views
/// average nine readings, each a probability map, and still pick on the cloth.
#[test]
fn views_of_the_observation_are_averaged() {
    let (depth, mask) = scene();
    let cfg = FoldsformerConfig::cpu();
    let m = model(&cfg);
    let goals: Vec<&[f32]> = (1..cfg.frames).map(|_| depth.as_slice()).collect();
    let mut cache = GoalCache::new();
    let paper = infer(&m, &depth, &goals, &mask, 224, false).unwrap();
    let one = infer_views(&m, &mut cache, &depth, &goals, &mask, 224, false, &[Motion::IDENTITY]).unwrap();
    assert_eq!((&one.pick_heatmap, &one.place_heatmap), (&paper.pick_heatmap, &paper.place_heatmap));
    assert_eq!((one.pick_px, one.place_px), (paper.pick_px, paper.place_px));
    let views = tta_views(cfg.img_px);
    assert!(
        views.iter().all(|v| v.deg.abs() <= 5.0 && v.shift.iter().all(|s| s.abs() <= 2.5)),
        "inside training's range"
    );
    // Each set: the identity first, no view twice; `wide` shifts 4 px and
    // `patch` every quarter of a 16 px patch (-4, 0, 4, 8) along each axis.
    for (set, n) in [(tta_views(112), 9), (wide_views(112), 9), (patch_views(16), 16)] {
        assert_eq!((set.len(), set[0]), (n, Motion::IDENTITY));
        assert!(set.iter().enumerate().all(|(i, a)| set[..i].iter().all(|b| a != b)), "{set:?}");
    }
    assert!(wide_views(112).iter().all(|v| v.deg == 0.0 && v.shift.iter().all(|s| [-4.0, 0.0, 4.0].contains(s))));
    assert!(patch_views(16).iter().all(|v| v.shift.iter().all(|s| [-4.0, 0.0, 4.0, 8.0].contains(s))));
    let nine = infer_views(&m, &mut cache, &depth, &goals, &mask, 224, true, &views).unwrap();
    assert!(nine.pick_heatmap.iter().chain(&nine.place_heatmap).all(|p| (0.0..=1.0).contains(p)));
    assert_ne!(nine.pick_heatmap, paper.pick_heatmap, "the other views change the mean");
    let (u, v) = (nine.pick_px[0] as usize, nine.pick_px[1] as usize);
    assert!(mask[v * 224 + u], "the pick {:?} lies on the cloth", nine.pick_px);
    assert!(nine.attention.is_some(), "the identity view's attention is kept");
    let moved = [Motion::shifted([4.0, 0.0])];
    let none = infer_views(&m, &mut cache, &depth, &goals, &mask, 224, true, &moved).unwrap();
    assert!(none.attention.is_none(), "no identity view, no attention that would not line up");
    assert!(infer_views(&m, &mut cache, &depth, &goals, &mask, 224, false, &[]).is_err(), "no views, an error");
}

#[test]
fn an_encoding_must_fit_the_observation_pass() {
    let cfg = FoldsformerConfig::cpu();
    let m = model(&cfg);
    let n = cfg.img_px;
    let goals = candle_core::Tensor::zeros((2, cfg.frames - 1, n, n), DType::F32, &Device::Cpu).unwrap();
    let obs = candle_core::Tensor::zeros((1, 1, n, n), DType::F32, &Device::Cpu).unwrap();
    let enc = m.encode_goals(&goals, false).unwrap();
    assert!(m.forward_encoded(&obs, &enc, false).unwrap_err().to_string().contains("2"), "batch 1 against 2");
    let enc1 = m.encode_goals(&goals.narrow(0, 0, 1).unwrap(), false).unwrap();
    assert!(m.forward_encoded(&obs, &enc1, true).unwrap_err().to_string().contains("capture"));
    assert!(m.encode_goals(&goals.narrow(1, 0, 3).unwrap(), false).is_err(), "3 sub-goals for a 5-sub-goal model");
}

#[test]
fn an_encoding_is_for_the_network_that_made_it() {
    let cfg = FoldsformerConfig::cpu();
    let (a, b) = (model(&cfg), model(&cfg));
    let n = cfg.img_px;
    let goals = candle_core::Tensor::zeros((1, cfg.frames - 1, n, n), DType::F32, &Device::Cpu).unwrap();
    let obs = candle_core::Tensor::zeros((1, 1, n, n), DType::F32, &Device::Cpu).unwrap();
    let enc = a.encode_goals(&goals, false).unwrap();
    assert!(a.clone().forward_encoded(&obs, &enc, false).is_ok(), "a clone is the same network");
    let err = b.forward_encoded(&obs, &enc, false).unwrap_err().to_string();
    assert!(err.contains("another network"), "{err}");
    // One cache serves both: each gets its own network's encoding.
    let (depth, mask) = scene();
    let five: Vec<&[f32]> = vec![&depth; 5];
    let mut cache = GoalCache::new();
    for m in [&a, &b, &a] {
        let got = infer_cached(m, &mut cache, &depth, &five, &mask, 224, false).unwrap();
        assert_eq!(got.pick_heatmap, infer(m, &depth, &five, &mask, 224, false).unwrap().pick_heatmap);
    }
}
