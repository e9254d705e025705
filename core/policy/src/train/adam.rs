//! Adam (no weight decay) with its moments in the open, so that a
//! checkpoint can hold them and a resumed run continues exactly.
//! (candle's `AdamW` keeps its moments private.)

use std::collections::HashMap;

use candle_core::backprop::GradStore;
use candle_core::{Tensor, Var};

use crate::error::{Context, PolicyError};
use crate::train::config::OptimizerConfig;

/// Adam over named variables.
#[derive(Debug)]
pub struct Adam {
    cfg: OptimizerConfig,
    vars: Vec<(String, Var)>,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
    /// Steps taken.
    pub step: u64,
}

impl Adam {
    /// Fresh moments (zeros) for `vars`, sorted by name.
    pub fn new(cfg: OptimizerConfig, mut vars: Vec<(String, Var)>) -> Result<Self, PolicyError> {
        vars.sort_by(|a, b| a.0.cmp(&b.0));
        let zeros = |v: &Var| v.as_tensor().zeros_like().ctx("adam moments");
        let m = vars.iter().map(|(_, v)| zeros(v)).collect::<Result<_, _>>()?;
        let v = vars.iter().map(|(_, v)| zeros(v)).collect::<Result<_, _>>()?;
        Ok(Self { cfg, vars, m, v, step: 0 })
    }

    /// One update from `grads`. A variable without a gradient is an error
    /// (it would silently never train).
    pub fn update(&mut self, grads: &GradStore) -> Result<(), PolicyError> {
        self.step += 1;
        let c = &self.cfg;
        let t = self.step as i32;
        let (b1, b2) = (c.beta1, c.beta2);
        let lr_t = c.lr * (1.0 - b2.powi(t)).sqrt() / (1.0 - b1.powi(t));
        // The bias-corrected form: eps scaled so that it equals the textbook
        // m_hat / (sqrt(v_hat) + eps).
        let eps_t = c.eps * (1.0 - b2.powi(t)).sqrt();
        for (k, (name, var)) in self.vars.iter().enumerate() {
            let g = grads
                .get(var.as_tensor())
                .ok_or_else(|| PolicyError::Input(format!("parameter {name} received no gradient")))?;
            let op = |what: &str| format!("adam {name} {what}");
            let m = ((&self.m[k] * b1).ctx(&op("m"))? + (g * (1.0 - b1)).ctx(&op("m"))?).ctx(&op("m"))?;
            let v = ((&self.v[k] * b2).ctx(&op("v"))? + (g.sqr().ctx(&op("v"))? * (1.0 - b2)).ctx(&op("v"))?)
                .ctx(&op("v"))?;
            let denom = v.sqrt().and_then(|s| s + eps_t).ctx(&op("denominator"))?;
            let delta = m.div(&denom).and_then(|d| d * lr_t).ctx(&op("delta"))?;
            let next = var.as_tensor().sub(&delta).ctx(&op("update"))?;
            var.set(&next).ctx(&op("set"))?;
            self.m[k] = m;
            self.v[k] = v;
        }
        Ok(())
    }

    /// The moments as named tensors (`m.<name>`, `v.<name>`).
    pub fn moments(&self) -> HashMap<String, Tensor> {
        let mut out = HashMap::new();
        for (k, (name, _)) in self.vars.iter().enumerate() {
            out.insert(format!("m.{name}"), self.m[k].clone());
            out.insert(format!("v.{name}"), self.v[k].clone());
        }
        out
    }

    /// Restores moments saved by `moments` after `step` steps (onto the
    /// parameters' device).
    pub fn restore(&mut self, moments: &HashMap<String, Tensor>, step: u64) -> Result<(), PolicyError> {
        for (k, (name, var)) in self.vars.iter().enumerate() {
            for (prefix, slot) in [("m", &mut self.m[k]), ("v", &mut self.v[k])] {
                let key = format!("{prefix}.{name}");
                let t =
                    moments.get(&key).ok_or_else(|| PolicyError::Input(format!("the optimiser state has no {key}")))?;
                if t.dims() != var.as_tensor().dims() {
                    return Err(PolicyError::Input(format!(
                        "the optimiser state's {key} has shape {:?}, the parameter {:?}",
                        t.dims(),
                        var.as_tensor().dims()
                    )));
                }
                *slot = t.to_device(var.device()).ctx("adam moments")?;
            }
        }
        self.step = step;
        Ok(())
    }
}

/// Binary cross-entropy with logits, mean over every element, in the
/// stable form max(x, 0) - x z + log(1 + exp(-|x|)). (candle's own
/// `binary_cross_entropy_with_logit` takes the log of a sigmoid, which
/// gives infinities once a logit passes about 17.)
pub fn bce_with_logits(logits: &Tensor, target: &Tensor) -> Result<Tensor, PolicyError> {
    let relu = logits.relu().ctx("bce")?;
    let xz = (logits * target).ctx("bce")?;
    let soft = logits
        .abs()
        .and_then(|a| a.neg())
        .and_then(|a| a.exp())
        .and_then(|e| e + 1.0)
        .and_then(|e| e.log())
        .ctx("bce")?;
    ((relu - xz).ctx("bce")? + soft).and_then(|l| l.mean_all()).ctx("bce")
}
