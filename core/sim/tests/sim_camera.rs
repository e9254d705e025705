//! The camera maps world to pixels and back, and the renderer's mask has
//! the area the geometry says.

use foldsformer_sim::{Camera, ClothSpec, Renderer};
mod common;
use common::sim;
use nalgebra::{Vector2, Vector3};

#[test]
fn world_to_pixel_to_world_round_trip_within_half_a_pixel() {
    for width in [64, 224, 500] {
        let cam = Camera::new(width).unwrap();
        let scale = cam.focal_px() / cam.height_m;
        for k in 0..400 {
            let x = ((k * 37) % 100) as f32 / 100.0 * 0.5 - 0.25;
            let y = ((k * 53) % 100) as f32 / 100.0 * 0.5 - 0.25;
            let z = ((k * 11) % 10) as f32 * 0.004;
            let p = Vector3::new(x, y, z);
            let uv = cam.pixel_from_world(p);
            let back = cam.world_from_pixel(uv, cam.depth_of(z));
            let err_px = (back - p).norm() * scale;
            assert!(err_px < 0.5, "{p:?} came back {back:?} ({err_px} px)");
            // And pixel -> world -> pixel.
            let uv2 = Vector2::new((k % width as usize) as f32, ((k * 7) % width as usize) as f32);
            let again = cam.pixel_from_world(cam.world_from_pixel(uv2, 0.6));
            assert!((again - uv2).norm() < 0.5);
        }
    }
}

#[test]
fn flat_square_mask_matches_its_analytic_area() {
    for (n, deg) in [(55usize, 0.0f32), (50, 30.0), (59, 45.0)] {
        let s = sim(&ClothSpec::square(n).rotated(deg));
        let cam = Camera::default();
        let frame = Renderer::new(cam).render(s.cloth());
        let side_m = (n - 1) as f32 * 0.00625;
        let px_per_m = cam.focal_px() / cam.depth_of(s.config().rest_height_m);
        let analytic = (side_m * px_per_m).powi(2);
        let got = frame.mask_area_px() as f32;
        assert!((got - analytic).abs() / analytic < 0.02, "square {n} at {deg} deg: {got} px vs {analytic}");
        // The depth image shows the cloth 5 mm above the table, the table at 0.65 m.
        let cloth_depth = frame.depth_m.iter().zip(&frame.mask).find(|(_, m)| **m).map(|(d, _)| *d).unwrap();
        assert!((cloth_depth - 0.645).abs() < 1e-4);
        assert!(frame.depth_m.iter().zip(&frame.mask).all(|(d, m)| *m || (*d - 0.65).abs() < 1e-6));
    }
}
