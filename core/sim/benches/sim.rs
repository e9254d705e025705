//! Criterion benchmarks of the simulator's hot paths: a full reference
//! pick-and-place of a 55 x 55 square (corner onto the opposite corner,
//! self-collision on, settling included) and a 224 x 224 render.
//!
//! `cargo bench -p foldsformer-sim --bench sim`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use foldsformer_sim::{
    Camera, ClothSpec, PickPlace, PickPlaceConfig, Renderer, Sim, SimConfig, keypoints, pick_and_place,
};

fn fold_55(c: &mut Criterion) {
    let fresh = || Sim::new(SimConfig::default(), &ClothSpec::square(55)).expect("valid cloth");
    let kp = keypoints::grid_keypoints(fresh().cloth()).expect("grid");
    let action = PickPlace::new(kp[0].xy(), kp[3].xy());
    let mut group = c.benchmark_group("sim");
    group.sample_size(10);
    group.bench_function("pick_and_place_55", |b| {
        b.iter_batched(
            fresh,
            |mut sim| pick_and_place(&mut sim, black_box(&action), &PickPlaceConfig::default()).expect("runs"),
            criterion::BatchSize::LargeInput,
        )
    });
    let mut folded = fresh();
    pick_and_place(&mut folded, &action, &PickPlaceConfig::default()).expect("runs");
    let mut renderer = Renderer::new(Camera::default());
    let mut frame = renderer.render(folded.cloth());
    group.bench_function("render_224", |b| b.iter(|| renderer.render_into(black_box(folded.cloth()), &mut frame)));
    group.finish();
}

criterion_group!(benches, fold_55);
criterion_main!(benches);
