//! The default layout: the 3-D world on the left; the camera's depth with
//! the action over it and the two heatmaps in the middle; metrics and the
//! step log on the right; attention maps and the training curves in tabs.

use rerun::blueprint::{
    Blueprint, Horizontal, Spatial2DView, Spatial3DView, Tabs, TextLogView, TimeSeriesView, Vertical,
};

use crate::paths;

/// The layout every recording of this program opens with.
pub fn default_blueprint() -> Blueprint {
    let world = Spatial3DView::new("World: cloth, actions, camera").with_origin("/").with_contents(["/world/**"]);
    let camera = Spatial2DView::new("Camera: depth and action").with_origin(format!("/{}", paths::CAMERA));
    let pick = Spatial2DView::new("Pick heatmap").with_origin(format!("/{}", paths::PICK_HEATMAP));
    let place = Spatial2DView::new("Place heatmap").with_origin(format!("/{}", paths::PLACE_HEATMAP));
    // The mosaic only: the single maps beneath it would draw over it.
    let attention =
        Spatial2DView::new("Attention").with_origin(format!("/{}", paths::ATTENTION)).with_contents(["$origin"]);
    let series =
        |name: &str, metric: &str| TimeSeriesView::new(name).with_origin(format!("/{}/{metric}", paths::METRICS));
    let metrics = Tabs::new([
        series("Distance to the expert (mm)", "mean_distance_to_expert_mm").into(),
        series("Cloth area (px)", "mask_area_px").into(),
        series("Highest particle (mm)", "max_height_mm").into(),
        series("Policy time (ms)", "policy_ms").into(),
        series("Training loss", "train").into(),
    ]);
    let log = TextLogView::new("Log").with_origin(format!("/{}", paths::LOG));
    let middle = Vertical::new([
        camera.into(),
        Tabs::new([Horizontal::new([pick.into(), place.into()]).with_name("Heatmaps").into(), attention.into()]).into(),
    ]);
    let right = Vertical::new([metrics.into(), log.into()]);
    Blueprint::new(Horizontal::new([world.into(), middle.into(), right.into()]).with_column_shares([2.0_f32, 1.6, 1.2]))
        .with_auto_views(false)
}
