//! The `foldsformer sim` commands as a user runs them: outputs on success,
//! one clear error and a non-zero exit on bad input.

use std::process::Command;

fn foldsformer(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_foldsformer")).args(args).output().expect("the binary runs")
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("foldsformer-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn sim_fold_writes_images_and_summary() {
    let out = tmp("fold");
    let o = foldsformer(&[
        "sim",
        "fold",
        "--cloth",
        "square:40",
        "--rotate-deg",
        "30",
        "--action",
        "112,60:112,160",
        "--action",
        "5,5:100,100",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let depth = image::open(out.join("depth.png")).unwrap();
    assert_eq!(depth.color(), image::ColorType::L16, "depth is 16-bit");
    let depth = depth.to_luma16();
    assert_eq!(depth.dimensions(), (224, 224));
    // The table reads 0.65 m = 6500 in 0.1 mm units; cloth is nearer.
    assert_eq!(depth.get_pixel(0, 0).0[0], 6500);
    assert!(depth.pixels().any(|p| p.0[0] < 6460));
    let mask = image::open(out.join("mask.png")).unwrap().to_luma8();
    assert!(mask.pixels().any(|p| p.0[0] == 255));
    image::open(out.join("rgb.png")).unwrap();
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let actions = summary["actions"].as_array().unwrap();
    assert_eq!(actions.len(), 2);
    assert!(actions[0]["grasped"].is_u64(), "the first action grasps the cloth");
    assert!(actions[1]["grasped"].is_null(), "the second picks the empty table corner");
    assert!(actions[0]["wall_ms"].as_f64().unwrap() > 0.0);
    assert_eq!(summary["cloth"]["shape"]["kind"], "square");
}

#[test]
fn garments_fold_too() {
    for cloth in ["tshirt", "shorts", "rect:30x20"] {
        let out = tmp(cloth.replace(':', "_").as_str());
        let o = foldsformer(&[
            "sim",
            "fold",
            "--cloth",
            cloth,
            "--action",
            "112,112:120,100",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{cloth}: {}", String::from_utf8_lossy(&o.stderr));
        assert!(out.join("summary.json").exists());
    }
}

#[test]
fn bad_input_gives_one_clear_error_and_a_non_zero_exit() {
    let out = tmp("bad");
    let out_s = out.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["sim", "fold", "--cloth", "square:0", "--out", out_s], "at least 2 x 2"),
        (&["sim", "fold", "--cloth", "hexagon", "--out", out_s], "square:N"),
        (&["sim", "fold", "--cloth", "square:-4", "--out", out_s], "square:N"),
        (&["sim", "fold", "--action", "1,2;3,4", "--out", out_s], "PICK_U,PICK_V:PLACE_U,PLACE_V"),
        (&["sim", "fold", "--action", "nan,2:3,4", "--out", out_s], "PICK_U,PICK_V:PLACE_U,PLACE_V"),
        (&["sim", "fold", "--action", "400,2:3,4", "--out", out_s], "outside"),
        (&["sim", "fold", "--rotate-deg", "inf", "--out", out_s], "rotation"),
        (&["sim", "fold", "--rotate-deg", "NaN", "--out", out_s], "rotation"),
        (&["sim", "bench", "--runs", "2"], "at least 5"),
    ];
    for (args, needle) in cases {
        let o = foldsformer(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    }
    assert!(!out.join("summary.json").exists(), "nothing is written when the input is bad");
}
