//! Training curves: the loss of every optimiser step and each epoch's
//! training and validation loss, on the `train_step` timeline.

use crate::error::StreamError;
use crate::paths;

/// Logs a training run's losses into a recording.
#[derive(Debug)]
pub struct TrainingLog {
    rec: rerun::RecordingStream,
}

fn err(e: rerun::RecordingStreamError) -> StreamError {
    StreamError::Rerun { what: "logging a loss".into(), why: e.to_string() }
}

impl TrainingLog {
    /// Logs into `rec`; names the series.
    pub fn new(rec: rerun::RecordingStream) -> Result<Self, StreamError> {
        for (name, label, colour) in [
            ("loss", "step loss (BCE, pick + place)", [120_u8, 160, 220, 255]),
            ("epoch_train_loss", "epoch mean training loss", [30, 90, 200, 255]),
            ("epoch_val_loss", "epoch validation loss", [220, 80, 40, 255]),
        ] {
            rec.log_static(
                format!("{}/train/{name}", paths::METRICS),
                &rerun::SeriesLines::new().with_names([label]).with_colors([colour]),
            )
            .map_err(err)?;
        }
        Ok(Self { rec })
    }

    /// The loss of optimiser step `step`.
    pub fn step(&self, step: u64, loss: f32) -> Result<(), StreamError> {
        self.rec.set_time_sequence(paths::TRAIN_STEP, step as i64);
        self.rec.log(format!("{}/train/loss", paths::METRICS), &rerun::Scalars::single(f64::from(loss))).map_err(err)
    }

    /// An epoch's losses, at the step it ended on.
    pub fn epoch(&self, step: u64, epoch: usize, train_loss: f32, val_loss: Option<f32>) -> Result<(), StreamError> {
        self.rec.set_time_sequence(paths::TRAIN_STEP, step as i64);
        self.rec
            .log(format!("{}/train/epoch_train_loss", paths::METRICS), &rerun::Scalars::single(f64::from(train_loss)))
            .map_err(err)?;
        if let Some(v) = val_loss {
            self.rec
                .log(format!("{}/train/epoch_val_loss", paths::METRICS), &rerun::Scalars::single(f64::from(v)))
                .map_err(err)?;
        }
        let text = format!(
            "epoch {}: training loss {train_loss:.4}{}",
            epoch + 1,
            val_loss.map_or(String::new(), |v| format!(", validation loss {v:.4}"))
        );
        self.rec.log(paths::LOG, &rerun::TextLog::new(text)).map_err(err)
    }

    /// Waits until everything is written.
    pub fn flush(&self) {
        let _ = self.rec.flush_blocking();
    }
}
