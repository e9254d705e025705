//! Where the network computes: `cpu` in every build, `cuda` or `cuda:N`
//! (the N-th GPU) in a build with the crate's opt-in `cuda` feature, which
//! turns on candle's CUDA backend and needs the CUDA toolkit (`nvcc`) to
//! build. Weights, batches and optimiser moments live on the chosen device;
//! checkpoints are written from it and read onto it, so a run trained on a
//! GPU resumes on the CPU and back.

use candle_core::Device;

use crate::error::{Context, PolicyError};

/// The device named by `spec`: `cpu`, `cuda` (GPU 0) or `cuda:N`.
pub fn parse_device(spec: &str) -> Result<Device, PolicyError> {
    let spec = spec.trim();
    if spec == "cpu" {
        return Ok(Device::Cpu);
    }
    let ordinal = match spec.strip_prefix("cuda") {
        Some("") => 0,
        Some(rest) => rest.strip_prefix(':').and_then(|n| n.parse::<usize>().ok()).ok_or_else(|| {
            PolicyError::Input(format!("device {spec:?}: write cuda:N with N the GPU's number, for example cuda:0"))
        })?,
        None => return Err(PolicyError::Input(format!("device {spec:?}: use cpu, cuda or cuda:N"))),
    };
    cuda(ordinal, spec)
}

#[cfg(feature = "cuda")]
fn cuda(ordinal: usize, spec: &str) -> Result<Device, PolicyError> {
    Device::new_cuda(ordinal).ctx(&format!("opening device {spec} (is there a GPU {ordinal} and its driver?)"))
}

#[cfg(not(feature = "cuda"))]
fn cuda(_ordinal: usize, spec: &str) -> Result<Device, PolicyError> {
    Err(PolicyError::Input(format!(
        "device {spec:?}: this program was built without CUDA; rebuild it with \
         `cargo build --release -p foldsformer --features cuda` (needs the CUDA toolkit's nvcc) or use --device cpu"
    )))
}

/// The matrix-product kernels the CPU runs in this build on this machine:
/// gemm's AVX-512 ones where the opt-in `avx512` feature is on and the CPU
/// has AVX-512F, else its AVX2 and FMA ones where the CPU has those, else
/// its portable ones. Builds or machines on different kernels add some
/// products up in another order: only runs on the same kernels give the
/// same values bit for bit.
pub fn cpu_matmul_kernels() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if cfg!(feature = "avx512") && std::arch::is_x86_feature_detected!("avx512f") {
            "AVX-512"
        } else if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            "AVX2+FMA"
        } else {
            "scalar"
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        "portable"
    }
}

/// The device as `parse_device` spells it.
pub fn device_name(dev: &Device) -> String {
    match dev.location() {
        candle_core::DeviceLocation::Cpu => "cpu".into(),
        candle_core::DeviceLocation::Cuda { gpu_id } => format!("cuda:{gpu_id}"),
        candle_core::DeviceLocation::Metal { gpu_id } => format!("metal:{gpu_id}"),
    }
}

/// Waits until `dev` has finished its queued work (for timings; a no-op on the CPU).
pub fn synchronize(dev: &Device) -> Result<(), PolicyError> {
    dev.synchronize().ctx("synchronising the device")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_is_always_there() {
        assert!(parse_device("cpu").unwrap().is_cpu());
        assert_eq!(device_name(&Device::Cpu), "cpu");
    }

    #[test]
    fn bad_names_say_what_to_write() {
        let e = parse_device("gpu").unwrap_err().to_string();
        assert!(e.contains("use cpu, cuda or cuda:N"), "{e}");
        let e = parse_device("cuda:x").unwrap_err().to_string();
        assert!(e.contains("cuda:N"), "{e}");
    }

    #[cfg(not(feature = "cuda"))]
    #[test]
    fn cuda_without_the_feature_says_how_to_get_it() {
        for spec in ["cuda", "cuda:1"] {
            let e = parse_device(spec).unwrap_err().to_string();
            assert!(e.contains("--features cuda"), "{e}");
        }
    }
}
