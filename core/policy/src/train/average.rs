//! Weight averaging: one network whose every parameter is the weighted
//! mean of the same parameter in several checkpoints of the same network
//! (a "model soup", Wortsman et al., ICML 2022; stochastic weight
//! averaging when the checkpoints are steps of one run). It only makes
//! sense for checkpoints that share an ancestor, such as two seeds of a
//! fine-tune from one starting checkpoint; that is the caller's choice.

use std::collections::HashMap;

use candle_core::Tensor;

use crate::config::FoldsformerConfig;
use crate::error::{Context, PolicyError};
use crate::init::param_specs;
use crate::train::checkpoint::check_weights;

/// One checkpoint's weights, its share of the mean, and where it came
/// from (for errors).
#[derive(Debug, Clone, Copy)]
pub struct Ingredient<'a> {
    /// The checkpoint's weights.
    pub weights: &'a HashMap<String, Tensor>,
    /// Its share before normalising (positive; the shares need not sum to 1).
    pub share: f64,
    /// The checkpoint, as the user named it.
    pub origin: &'a str,
}

/// The shares of `ingredients` divided by their sum: they must be
/// positive and finite, and there must be at least two ingredients.
pub fn normalised_shares(ingredients: &[Ingredient<'_>]) -> Result<Vec<f64>, PolicyError> {
    if ingredients.len() < 2 {
        return Err(PolicyError::Input(format!(
            "averaging needs at least two checkpoints, got {}: name each with --checkpoint",
            ingredients.len()
        )));
    }
    for i in ingredients {
        if !(i.share.is_finite() && i.share > 0.0) {
            return Err(PolicyError::Input(format!(
                "{}: share {} is not a positive number: give each checkpoint a share above 0",
                i.origin, i.share
            )));
        }
    }
    let total: f64 = ingredients.iter().map(|i| i.share).sum();
    if !total.is_finite() {
        return Err(PolicyError::Input(format!(
            "the shares sum to {total}: give shares of an ordinary size (they are normalised to sum to 1)"
        )));
    }
    Ok(ingredients.iter().map(|i| i.share / total).collect())
}

/// The weighted mean of `ingredients`' parameters, each checked against
/// `cfg` first (every ingredient must be a checkpoint of this network),
/// and the normalised shares it used (`normalised_shares`).
pub fn average_weights(
    cfg: &FoldsformerConfig,
    ingredients: &[Ingredient<'_>],
) -> Result<(HashMap<String, Tensor>, Vec<f64>), PolicyError> {
    let shares = normalised_shares(ingredients)?;
    for i in ingredients {
        check_weights(cfg, i.weights, i.origin)?;
    }
    let mut out = HashMap::new();
    for (name, _, _) in param_specs(cfg) {
        let mut sum: Option<Tensor> = None;
        for (i, share) in ingredients.iter().zip(&shares) {
            let term = i.weights[&name].affine(*share, 0.0).ctx(&name)?;
            sum = Some(match sum {
                None => term,
                Some(s) => (s + term).ctx(&name)?,
            });
        }
        if let Some(s) = sum {
            out.insert(name, s);
        }
    }
    Ok((out, shares))
}

#[cfg(test)]
mod tests {
    use candle_core::Device;

    use super::*;
    use crate::config::Variant;
    use crate::init::init_varmap;
    use crate::train::checkpoint::varmap_tensors;

    fn small(variant: Variant) -> FoldsformerConfig {
        let mut cfg = FoldsformerConfig::cpu().with_variant(variant);
        cfg.img_px = 32;
        cfg.dim = 16;
        cfg.heads = 2;
        cfg.blocks = 1;
        cfg.mlp_hidden = 32;
        cfg.decoder_channels = vec![8, 8, 8, 8];
        cfg
    }

    fn weights(cfg: &FoldsformerConfig, seed: u64) -> HashMap<String, Tensor> {
        varmap_tensors(&init_varmap(cfg, seed, &Device::Cpu).unwrap()).unwrap()
    }

    fn values(t: &Tensor) -> Vec<f32> {
        t.flatten_all().unwrap().to_vec1().unwrap()
    }

    #[test]
    fn every_parameter_is_the_weighted_mean() {
        let cfg = small(Variant::Full);
        let (a, b) = (weights(&cfg, 1), weights(&cfg, 2));
        let (soup, _) = average_weights(
            &cfg,
            &[Ingredient { weights: &a, share: 3.0, origin: "a" }, Ingredient { weights: &b, share: 1.0, origin: "b" }],
        )
        .unwrap();
        check_weights(&cfg, &soup, "soup").unwrap();
        let mut differing = 0;
        for (name, _, _) in param_specs(&cfg) {
            let (va, vb, vs) = (values(&a[&name]), values(&b[&name]), values(&soup[&name]));
            for ((x, y), s) in va.iter().zip(&vb).zip(&vs) {
                assert!((s - (0.75 * x + 0.25 * y)).abs() <= 1e-6 * (1.0 + x.abs() + y.abs()), "{name}");
            }
            differing += usize::from(va != vb);
        }
        // The two seeds differ, so the test compares real means.
        assert!(differing > 0);
    }

    #[test]
    fn refuses_one_checkpoint_a_bad_share_and_another_network() {
        let cfg = small(Variant::Full);
        let a = weights(&cfg, 1);
        let one = average_weights(&cfg, &[Ingredient { weights: &a, share: 1.0, origin: "a" }]);
        assert!(one.unwrap_err().to_string().contains("at least two"));
        let zero = average_weights(
            &cfg,
            &[Ingredient { weights: &a, share: 1.0, origin: "a" }, Ingredient { weights: &a, share: 0.0, origin: "z" }],
        );
        assert!(zero.unwrap_err().to_string().contains("z: share 0"));
        let huge = [
            Ingredient { weights: &a, share: 1e308, origin: "a" },
            Ingredient { weights: &a, share: 1e308, origin: "b" },
        ];
        assert!(normalised_shares(&huge).unwrap_err().to_string().contains("sum to inf"));
        let nan = [
            Ingredient { weights: &a, share: 1.0, origin: "a" },
            Ingredient { weights: &a, share: f64::NAN, origin: "n" },
        ];
        assert!(normalised_shares(&nan).unwrap_err().to_string().contains("n: share NaN"));
        let gc = weights(&small(Variant::GoalConditioned), 1);
        let mixed = average_weights(
            &cfg,
            &[
                Ingredient { weights: &a, share: 1.0, origin: "a" },
                Ingredient { weights: &gc, share: 1.0, origin: "gc" },
            ],
        );
        let e = mixed.unwrap_err().to_string();
        assert!(e.contains("gc has no tensor") || e.contains("gc: tensor"), "{e}");
    }
}
