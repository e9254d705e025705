//! The network's work shared among threads gives the values one thread
//! gives, bit for bit: matrix products split among candle's threads
//! (vendor/README.md, item 2) and the fused ops' rows, each computed inside
//! a one-thread rayon pool (nothing is shared) and outside it (shared among
//! two); the affine op and strided copies (item 5), which candle always
//! shares, against the same arithmetic written out element by element.
//!
//! Two threads are asked of candle through its environment variables, in
//! a child process of this test binary, so the sharing is exercised on a
//! machine of any core count.

use candle_core::{Device, Tensor};
use foldsformer_policy::fused;

const CHILD: &str = "FOLDSFORMER_THREADS_TEST_CHILD";

fn pattern(shape: &[usize], seed: u64) -> candle_core::Result<Tensor> {
    // A fixed pattern, not the global RNG: the same numbers on every run.
    let n: usize = shape.iter().product();
    let v: Vec<f32> =
        (0..n).map(|i| (((i as u64 * 2654435761 + seed * 97) % 1000) as f32 / 500.0 - 1.0) * 1.7).collect();
    Tensor::from_vec(v, shape, &Device::Cpu)
}

fn values(t: &Tensor) -> candle_core::Result<Vec<f32>> {
    t.flatten_all()?.to_vec1::<f32>()
}

/// Every op of the check, as the network calls them.
fn outputs() -> candle_core::Result<Vec<(String, Vec<f32>)>> {
    let mut out = Vec::new();
    // Products: tall, wide, a weight gradient's shape (long k, several depth
    // blocks), one whose halves would take gemm's small-size path (128 x 64
    // x 600: split into 64-row halves, its depth blocks would change), a
    // transposed operand, and a batch of large ones.
    for (m, k, n) in [(1176, 256, 768), (96, 300, 1400), (256, 2352, 512), (128, 600, 64), (70, 700, 130)] {
        let a = pattern(&[m, k], 1)?;
        let b = pattern(&[k, n], 2)?;
        out.push((format!("{m} x {k} x {n}"), values(&a.matmul(&b)?)?));
        let bt = pattern(&[n, k], 3)?.t()?;
        out.push((format!("{m} x {k} x {n}, transposed rhs"), values(&a.matmul(&bt)?)?));
    }
    let a = pattern(&[3, 200, 256], 4)?;
    let b = pattern(&[3, 256, 300], 5)?;
    out.push(("batch of 3, 200 x 256 x 300".into(), values(&a.matmul(&b)?)?));
    // The fused ops.
    let x = pattern(&[6, 8, 196, 196], 6)?;
    out.push(("softmax".into(), values(&fused::softmax_last_dim(&x)?)?));
    out.push(("gelu".into(), values(&fused::gelu_erf(&x)?)?));
    let h = pattern(&[1176, 256], 7)?;
    let (w, bias) = (pattern(&[256], 8)?, pattern(&[256], 9)?);
    out.push(("layer norm".into(), values(&fused::layer_norm(&h, &w, &bias, 1e-6)?)?));
    Ok(out)
}

/// Whether this is the child run of test `name` with candle on two
/// threads. The parent (every plain run) starts that child, checks that it
/// passed, and returns false.
fn in_two_thread_child(name: &str) -> bool {
    if std::env::var_os(CHILD).is_some() {
        assert_eq!(candle_core::utils::get_num_threads(), 2);
        return true;
    }
    let exe = std::env::current_exe().expect("the test binary's path");
    let status = std::process::Command::new(exe)
        .args(["--exact", name, "--nocapture"])
        .env(CHILD, "1")
        .env("RAYON_NUM_THREADS", "2")
        .env("CANDLE_NUM_THREADS", "2")
        .status()
        .expect("the test binary runs again");
    assert!(status.success(), "the two-thread check of {name} failed (its output is above)");
    false
}

#[test]
fn work_shared_among_threads_gives_one_threads_values_bit_for_bit() {
    if !in_two_thread_child("work_shared_among_threads_gives_one_threads_values_bit_for_bit") {
        return;
    }
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a one-thread pool");
    let alone = one.install(outputs).expect("one thread's outputs");
    let shared = outputs().expect("two threads' outputs");
    assert_eq!(alone.len(), shared.len());
    for ((name, a), (_, b)) in alone.iter().zip(&shared) {
        assert_eq!(a.len(), b.len(), "{name}");
        let differ = a.iter().zip(b).filter(|(x, y)| x.to_bits() != y.to_bits()).count();
        assert_eq!(differ, 0, "{name}: {differ} of {} values differ between one thread and two", a.len());
    }
}

#[test]
fn the_shared_affine_op_and_strided_copies_give_each_value_as_written_out() {
    if !in_two_thread_child("the_shared_affine_op_and_strided_copies_give_each_value_as_written_out") {
        return;
    }
    // Attention's scaling of its logits: v * mul + add, mul and add in f32.
    let x = pattern(&[6, 8, 196, 196], 6).expect("a pattern");
    let scaled = values(&(&x * 0.17).expect("affine")).expect("values");
    let want: Vec<f32> = values(&x).expect("values").iter().map(|&v| v * 0.17f64 as f32 + 0f32).collect();
    assert_eq!(scaled.len(), want.len());
    assert!(scaled.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()), "the affine op's values differ");
    // The heads' transpose [6, 196, 8, 32] -> [6, 8, 196, 32] and the keys'
    // [48, 196, 32] -> [48, 32, 196], made contiguous.
    let src = pattern(&[6, 196, 8, 32], 10).expect("a pattern");
    let v = values(&src).expect("values");
    let got = values(&src.transpose(1, 2).and_then(|t| t.contiguous()).expect("heads")).expect("values");
    let mut want = Vec::with_capacity(v.len());
    for n in 0..6 {
        for h in 0..8 {
            for t in 0..196 {
                want.extend_from_slice(&v[((n * 196 + t) * 8 + h) * 32..][..32]);
            }
        }
    }
    assert!(got == want, "the heads' transpose differs");
    let src = pattern(&[48, 196, 32], 11).expect("a pattern");
    let v = values(&src).expect("values");
    let got = values(&src.transpose(1, 2).and_then(|t| t.contiguous()).expect("keys")).expect("values");
    let want: Vec<f32> = (0..48)
        .flat_map(|b| (0..32).flat_map(move |d| (0..196).map(move |t| (b, t, d))))
        .map(|(b, t, d)| v[(b * 196 + t) * 32 + d])
        .collect();
    assert!(got == want, "the keys' transpose differs");
}
