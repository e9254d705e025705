//! A real camera to a grasp, as a robotics researcher runs it: `sim
//! capture` makes a RealSense-like capture, `act` says where to pick and
//! place, a ROS 2 bag of the same capture gives the same answer, and
//! `serve` answers concurrent clients (and tools/robot/client.py) as `act`
//! does; bad captures and bad requests get one clear refusal each.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

use base64::Engine;
use serde_json::Value;

mod common;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn foldsformer(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_foldsformer"))
        .current_dir(root())
        .env("FOLDSFORMER_RERUN", "off")
        .args(args)
        .output()
        .expect("the binary runs")
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("foldsformer-robot-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn stdout(o: &std::process::Output) -> String {
    assert!(o.status.success(), "failed: {}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The one error line of a refused command.
fn refused(o: &std::process::Output) -> String {
    assert!(!o.status.success(), "should have failed: {}", String::from_utf8_lossy(&o.stdout));
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!err.contains("panicked"), "a panic: {err}");
    err
}

/// A synthetic Double Triangle capture (640 x 480, 0.8 m, tilted 8 degrees, noise and holes).
fn capture(name: &str, extra: &[&str]) -> PathBuf {
    let dir = tmp(name);
    let mut args =
        vec!["sim", "capture", "--task", "double-triangle", "--rotate-deg", "20", "--out", dir.to_str().unwrap()];
    args.extend_from_slice(extra);
    stdout(&foldsformer(&args));
    dir
}

fn path(dir: &Path, file: &str) -> String {
    dir.join(file).to_string_lossy().into_owned()
}

fn act_json(dir: &Path, depth: &str, camera: &[&str]) -> Value {
    let mut args = vec!["act", "--depth", depth, "--mask"];
    let mask = path(dir, "mask.png");
    args.push(&mask);
    args.extend_from_slice(camera);
    args.extend_from_slice(&["--task", "double-triangle", "--json", "--archive", "off"]);
    serde_json::from_str(&stdout(&foldsformer(&args))).expect("act --json prints JSON")
}

fn xy(v: &Value) -> [f64; 2] {
    [v[0].as_f64().unwrap(), v[1].as_f64().unwrap()]
}

fn dist_mm(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt() * 1000.0
}

#[test]
fn act_picks_a_captured_cloth_where_the_expert_would_and_archives_the_capture() {
    let dir = capture("act", &[]);
    let cal = path(&dir, "calibration.json");
    let truth: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("truth.json")).unwrap()).unwrap();
    let a = act_json(&dir, &path(&dir, "depth.png"), &["--calibration", &cal]);
    assert_eq!(
        (a["task"].as_str(), a["step"].as_u64(), a["steps"].as_u64()),
        (Some("double-triangle"), Some(1), Some(2))
    );
    // The calibration's base frame is the simulator's table: the grasp is the expert's, the place
    // within the model's own error (from the ideal camera too it places 26 mm from the expert;
    // tests/tests/robot_camera.rs holds the capture to the ideal camera within 10 mm).
    let pick_mm = dist_mm(xy(&a["pick_base_m"]), xy(&truth["expert_pick_m"]));
    let place_mm = dist_mm(xy(&a["place_base_m"]), xy(&truth["expert_place_m"]));
    assert!(pick_mm < 10.0 && place_mm < 40.0, "pick {pick_mm:.1} mm, place {place_mm:.1} mm from the expert's");
    // The pick's pixel of the capture is on the cloth of the mask.
    let px = xy(&a["pick"]["capture_px"]);
    let mask = image::open(dir.join("mask.png")).unwrap().to_luma8();
    assert!(mask.get_pixel(px[0].round() as u32, px[1].round() as u32).0[0] > 0, "pick at {px:?} is off the cloth");

    // The pixels, the confidences and the times are in the answer.
    assert_eq!(a["pick_px"], a["pick"]["capture_px"]);
    assert_eq!(a["place_px"], a["place"]["capture_px"]);
    for c in ["pick_confidence", "place_confidence"] {
        let c = a[c].as_f64().unwrap();
        assert!(c > 0.0 && c <= 1.0, "{a}");
    }
    assert!(a["total_ms"].as_f64().unwrap() >= a["policy_ms"].as_f64().unwrap());

    // The mask from the colour image by the documented rule: the same grasp within 2 mm.
    let mut args = vec!["act", "--depth"];
    let (depth, colour) = (path(&dir, "depth.png"), path(&dir, "colour.png"));
    args.extend_from_slice(&[
        &depth,
        "--colour",
        &colour,
        "--calibration",
        &cal,
        "--task",
        "double-triangle",
        "--json",
        "--archive",
        "off",
    ]);
    let by_colour: Value = serde_json::from_str(&stdout(&foldsformer(&args))).unwrap();
    let d = dist_mm(xy(&a["pick"]["camera_m"]), xy(&by_colour["pick"]["camera_m"]));
    assert!(d < 2.0, "the colour rule's pick is {d:.2} mm from the mask's");

    // The plane in a calibration, of any length and either sign: the fitted one's grasp.
    let plane = &a["table_plane"];
    let n: Vec<f64> = plane["normal"].as_array().unwrap().iter().map(|v| -2.0 * v.as_f64().unwrap()).collect();
    let mut with_plane: Value = serde_json::from_str(&std::fs::read_to_string(&cal).unwrap()).unwrap();
    with_plane["table_plane"] =
        serde_json::json!({ "normal": n, "height_m": -2.0 * plane["height_m"].as_f64().unwrap() });
    let cal_plane = path(&dir, "calibration-plane.json");
    std::fs::write(&cal_plane, with_plane.to_string()).unwrap();
    let c = act_json(&dir, &path(&dir, "depth.png"), &["--calibration", &cal_plane]);
    let d = dist_mm(xy(&a["pick"]["camera_m"]), xy(&c["pick"]["camera_m"]));
    assert!(d < 2.0, "the calibration's plane gives a pick {d:.2} mm from the fitted plane's");
    // A base frame that is not a rigid transform is refused, naming it.
    with_plane["base_from_camera"] = serde_json::json!([[0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1]]);
    std::fs::write(&cal_plane, with_plane.to_string()).unwrap();
    let err = refused(&foldsformer(&[
        "act",
        "--depth",
        &path(&dir, "depth.png"),
        "--calibration",
        &cal_plane,
        "--mask",
        &path(&dir, "mask.png"),
    ]));
    assert!(err.contains("base_from_camera") && err.contains("not a rotation"), "{err}");

    // The same capture as float metres with the intrinsics on the command line: the same grasp within 2 mm.
    let b = act_json(&dir, &path(&dir, "depth.npy"), &["--intrinsics", "615,615,319.5,239.5"]);
    let d = dist_mm(xy(&a["pick"]["camera_m"]), xy(&b["pick"]["camera_m"]));
    assert!(d < 2.0, ".npy and PNG picks {d:.2} mm apart");

    // The archive holds the capture beside the network's view, its heatmaps and the action.
    let rec = tmp("act-archive");
    let o = foldsformer(&[
        "act",
        "--depth",
        &path(&dir, "depth.png"),
        "--calibration",
        &cal,
        "--mask",
        &path(&dir, "mask.png"),
        "--task",
        "double-triangle",
        "--archive",
        rec.to_str().unwrap(),
        "--heatmaps",
        rec.to_str().unwrap(),
    ]);
    let text = stdout(&o);
    assert!(text.contains("pick :") && text.contains("base (") && text.contains("confidence: pick"), "{text}");
    // The heatmaps over the capture: its size, hot at the chosen pixel.
    for (name, at) in [("pick_heatmap.png", xy(&a["pick_px"])), ("place_heatmap.png", xy(&a["place_px"]))] {
        let img = image::open(rec.join(name)).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (640, 480));
        let p = img.get_pixel(at[0].round() as u32, at[1].round() as u32).0;
        assert!(p[0] > 200 && p[0] > p[2], "{name} at the chosen pixel is {p:?}, not hot");
    }
    let mcap = rec.join("double-triangle.mcap");
    let inspect = stdout(&foldsformer(&["inspect", mcap.to_str().unwrap()]));
    for topic in
        ["/capture/depth", "/capture/mask", "/capture/answer", "/camera/depth", "/policy/pick_heatmap", "/actions"]
    {
        assert!(inspect.contains(topic), "{topic} missing from the archive:\n{inspect}");
    }
    let episode = foldsformer_record::archive::read_archive(&mcap).unwrap();
    assert_eq!((episode.observations.len(), episode.actions.len(), episode.truncated.as_deref()), (1, 1, None));
    assert!(episode.heatmaps[0][0].is_some());
    // Rerun reads it: `rerun mcap convert`, then `rerun rrd verify` (common::rerun_verifies).
    if Command::new("rerun").arg("--version").output().is_ok_and(|o| o.status.success()) {
        let rrd = rec.join("act.rrd");
        let o = Command::new("rerun")
            .args(["mcap", "convert", mcap.to_str().unwrap(), "-o", rrd.to_str().unwrap()])
            .env("RERUN_ANALYTICS", "0")
            .output()
            .unwrap();
        assert!(o.status.success(), "rerun mcap convert: {}", String::from_utf8_lossy(&o.stderr));
    }
    common::rerun_verifies(&rec.join("act.rrd"));
    let cap = episode.capture.expect("the archive holds the capture");
    assert_eq!((cap.width_px, cap.height_px, cap.k[0], cap.k[2]), (640, 480, 615.0, 319.5));
    assert_eq!(cap.depth_m, foldsformer_record::capture::read_depth(&dir.join("depth.png"), 0.001).unwrap().depth_m);
    assert_eq!(cap.answer["pick"], a["pick"]);
}

#[test]
fn a_ros2_bag_of_the_capture_gives_the_same_answer() {
    let dir = capture("bag", &[]);
    let bag = dir.join("capture.mcap");
    let py = Command::new("python3")
        .args([
            root().join("tests/python/ros2_bag.py").to_str().unwrap(),
            &path(&dir, "depth.png"),
            &path(&dir, "calibration.json"),
            bag.to_str().unwrap(),
            "--messages",
            "3",
        ])
        .output();
    let ok = py.as_ref().is_ok_and(|o| o.status.success());
    if !ok {
        let why = py.map_or_else(|e| e.to_string(), |o| String::from_utf8_lossy(&o.stderr).into_owned());
        assert!(
            std::env::var_os("FOLDSFORMER_REQUIRE_PYTHON").is_none(),
            "FOLDSFORMER_REQUIRE_PYTHON: tests/python/ros2_bag.py (pip install mcap-ros2-support) failed: {why}"
        );
        eprintln!("skipped: no python3 with mcap-ros2-support ({why})");
        return;
    }
    let from_png = act_json(&dir, &path(&dir, "depth.png"), &["--intrinsics", "615,615,319.5,239.5"]);
    let o = foldsformer(&[
        "act",
        "--bag",
        bag.to_str().unwrap(),
        "--bag-index",
        "2",
        "--mask",
        &path(&dir, "mask.png"),
        "--task",
        "double-triangle",
        "--json",
        "--archive",
        "off",
    ]);
    let from_bag: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(from_bag["pick"], from_png["pick"]);
    assert_eq!(from_bag["place"], from_png["place"]);
    // A topic that is not there, and a message past the end, are named.
    let o = foldsformer(&[
        "act",
        "--bag",
        bag.to_str().unwrap(),
        "--depth-topic",
        "/camera/color",
        "--mask",
        &path(&dir, "mask.png"),
    ]);
    let err = refused(&o);
    assert!(
        err.contains("no sensor_msgs/msg/Image topic /camera/color") && err.contains("/camera/depth/image_rect_raw"),
        "{err}"
    );
    let o =
        foldsformer(&["act", "--bag", bag.to_str().unwrap(), "--bag-index", "3", "--mask", &path(&dir, "mask.png")]);
    assert!(refused(&o).contains("has 3 messages"));
}

#[test]
fn act_refuses_captures_it_cannot_use_with_one_clear_error() {
    let dir = capture("bad", &[]);
    let (depth, mask, cal) = (path(&dir, "depth.png"), path(&dir, "mask.png"), path(&dir, "calibration.json"));
    // A mask of another size.
    let small = dir.join("small.png");
    image::GrayImage::new(320, 240).save(&small).unwrap();
    let err =
        refused(&foldsformer(&["act", "--depth", &depth, "--calibration", &cal, "--mask", small.to_str().unwrap()]));
    assert!(err.contains("320 x 240") && err.contains("640 x 480"), "{err}");
    // No cloth in the mask.
    let empty = dir.join("empty.png");
    image::GrayImage::new(640, 480).save(&empty).unwrap();
    let err =
        refused(&foldsformer(&["act", "--depth", &depth, "--calibration", &cal, "--mask", empty.to_str().unwrap()]));
    assert!(err.contains("there is no cloth"), "{err}");
    // A colour image is not a depth capture.
    let rgb = dir.join("rgb.png");
    image::RgbImage::new(640, 480).save(&rgb).unwrap();
    let err = refused(&foldsformer(&["act", "--depth", rgb.to_str().unwrap(), "--calibration", &cal, "--mask", &mask]));
    assert!(err.contains("16-bit grey"), "{err}");
    // Intrinsics that are not four numbers, or whose principal point is outside the image.
    let err = refused(&foldsformer(&["act", "--depth", &depth, "--intrinsics", "615,615,320", "--mask", &mask]));
    assert!(err.contains("FX,FY,CX,CY"), "{err}");
    let err = refused(&foldsformer(&["act", "--depth", &depth, "--intrinsics", "615,615,0.5,0.5e4", "--mask", &mask]));
    assert!(err.contains("principal point"), "{err}");
    // A step past the task's.
    let err = refused(&foldsformer(&[
        "act",
        "--depth",
        &depth,
        "--calibration",
        &cal,
        "--mask",
        &mask,
        "--task",
        "double-triangle",
        "--step",
        "3",
    ]));
    assert!(err.contains("steps 1 to 2"), "{err}");
    // The cloth cut by the image's edge: a camera too close to hold it.
    let close = capture("close", &["--height-m", "0.35", "--tilt-deg", "0"]);
    let err = refused(&foldsformer(&[
        "act",
        "--depth",
        &path(&close, "depth.png"),
        "--calibration",
        &path(&close, "calibration.json"),
        "--mask",
        &path(&close, "mask.png"),
    ]));
    assert!(err.contains("cut by the edge"), "{err}");
}

/// A running `foldsformer serve`, stopped when dropped.
struct Server {
    child: Child,
    addr: String,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn serve(args: &[&str]) -> Server {
    let mut child = Command::new(env!("CARGO_BIN_EXE_foldsformer"))
        .current_dir(root())
        .arg("serve")
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("the binary runs");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
    let addr = line.split("http://").nth(1).and_then(|s| s.split_whitespace().next()).unwrap_or_default().to_string();
    assert!(!addr.is_empty(), "serve printed: {line}");
    Server { child, addr }
}

/// One HTTP request: its status and JSON body.
fn http(addr: &str, method: &str, url: &str, body: &str, token: Option<&str>) -> (u16, Value) {
    let mut s = TcpStream::connect(addr).unwrap();
    let auth = token.map_or(String::new(), |t| format!("Authorization: Bearer {t}\r\n"));
    write!(
        s,
        "{method} {url} HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\n{auth}Content-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut text = String::new();
    s.read_to_string(&mut text).unwrap();
    let status = text.split_whitespace().nth(1).and_then(|c| c.parse().ok()).unwrap_or(0);
    let body = text.split_once("\r\n\r\n").map_or("", |(_, b)| b);
    (status, serde_json::from_str(body).unwrap_or(Value::Null))
}

fn b64(bytes: &[u8]) -> String {
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

fn act_request(dir: &Path, client: &str) -> Value {
    serde_json::json!({
        "client": client,
        "task": "double-triangle",
        "step": 1,
        "intrinsics": { "fx": 615.0, "fy": 615.0, "cx": 319.5, "cy": 239.5 },
        "depth": { "png_base64": b64(&std::fs::read(dir.join("depth.png")).unwrap()) },
        "mask": { "png_base64": b64(&std::fs::read(dir.join("mask.png")).unwrap()) },
    })
}

#[test]
fn serve_answers_concurrent_clients_as_act_does_and_refuses_bad_requests() {
    let dir = capture("serve", &[]);
    let want = act_json(&dir, &path(&dir, "depth.png"), &["--intrinsics", "615,615,319.5,239.5"]);
    let server = serve(&["--bind", "127.0.0.1:0", "--max-request-mb", "2", "--threads", "2"]);
    let addr = server.addr.clone();
    let (status, health) = http(&addr, "GET", "/v1/health", "", None);
    assert_eq!(status, 200, "{health}");
    assert!(health["tasks"].as_array().unwrap().iter().any(|t| t == "double-triangle"));

    // Four clients at once, each twice (the second from its cached encoding): act's answer every time.
    let answers: Vec<Value> = std::thread::scope(|s| {
        let jobs: Vec<_> = (0..4)
            .map(|k| {
                let (addr, body) = (addr.clone(), act_request(&dir, &format!("robot-{k}")).to_string());
                s.spawn(move || (0..2).map(|_| http(&addr, "POST", "/v1/act", &body, None)).collect::<Vec<_>>())
            })
            .collect();
        jobs.into_iter()
            .flat_map(|j| j.join().unwrap())
            .map(|(status, v)| {
                assert_eq!(status, 200, "{v}");
                v
            })
            .collect()
    });
    assert_eq!(answers.len(), 8);
    for a in &answers {
        assert_eq!((&a["pick"], &a["place"]), (&want["pick"], &want["place"]));
    }

    // A robot's loop keeps its first step's table frame for the next.
    let mut first = act_request(&dir, "loop");
    first["keep_frame"] = true.into();
    assert_eq!(http(&addr, "POST", "/v1/act", &first.to_string(), None).0, 200);
    first["step"] = 2.into();
    let (status, second) = http(&addr, "POST", "/v1/act", &first.to_string(), None);
    assert_eq!(status, 200, "{second}");
    assert_eq!(second["camera_from_table"], answers[0]["camera_from_table"]);

    // The client example a robot script copies.
    let py = Command::new("python3")
        .args([
            root().join("tools/robot/client.py").to_str().unwrap(),
            "--url",
            &format!("http://{addr}"),
            "--depth",
            &path(&dir, "depth.png"),
            "--mask",
            &path(&dir, "mask.png"),
            "--calibration",
            &path(&dir, "calibration.json"),
            "--task",
            "double-triangle",
        ])
        .output();
    match py {
        Ok(o) if o.status.success() => {
            let a: Value = serde_json::from_slice(&o.stdout).unwrap();
            assert_eq!((&a["pick"], &a["place"]), (&want["pick"], &want["place"]));
            assert!(a["pick_base_m"].is_array(), "the calibration's base frame comes back: {a}");
        }
        other => assert!(
            std::env::var_os("FOLDSFORMER_REQUIRE_PYTHON").is_none(),
            "FOLDSFORMER_REQUIRE_PYTHON: tools/robot/client.py failed: {other:?}"
        ),
    }

    // Bad requests: each a 4xx with a message that says what to fix.
    let good = act_request(&dir, "bad");
    let mut wrong_task = good.clone();
    wrong_task["task"] = "fold-a-swan".into();
    let mut small_mask = good.clone();
    small_mask["mask"] = serde_json::json!({ "format": "u8", "width": 4, "height": 4, "data_base64": b64(&[255; 16]) });
    let mut no_cloth = good.clone();
    no_cloth["mask"] =
        serde_json::json!({ "format": "u8", "width": 640, "height": 480, "data_base64": b64(&vec![0; 640 * 480]) });
    let mut short = good.clone();
    short["depth"] =
        serde_json::json!({ "format": "f32_m", "width": 640, "height": 480, "data_base64": b64(&[0; 12]) });
    let mut no_intrinsics = good.clone();
    no_intrinsics.as_object_mut().unwrap().remove("intrinsics");
    let mut nan_fx = good.clone();
    nan_fx["intrinsics"]["fx"] = "NaN".into();
    let mut zero_fx = good.clone();
    zero_fx["intrinsics"]["fx"] = 0.0.into();
    let mut not_rigid = good.clone();
    not_rigid["base_from_camera"] = serde_json::json!([[0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1]]);
    let mut step2_no_frame = good.clone();
    step2_no_frame["step"] = 2.into();
    step2_no_frame["keep_frame"] = true.into();
    let huge = format!("{{\"client\": \"{}\"}}", "x".repeat(2_100_000));
    for (body, method, url, status, says) in [
        ("{not json".to_string(), "POST", "/v1/act", 400, "not an act request"),
        (wrong_task.to_string(), "POST", "/v1/act", 400, "unknown task"),
        (no_intrinsics.to_string(), "POST", "/v1/act", 400, "missing field `intrinsics`"),
        (nan_fx.to_string(), "POST", "/v1/act", 400, "not an act request"),
        (zero_fx.to_string(), "POST", "/v1/act", 400, "focal lengths are positive"),
        (small_mask.to_string(), "POST", "/v1/act", 400, "must match"),
        (short.to_string(), "POST", "/v1/act", 400, "do not hold 640 x 480"),
        (no_cloth.to_string(), "POST", "/v1/act", 422, "there is no cloth"),
        (not_rigid.to_string(), "POST", "/v1/act", 400, "not a rotation"),
        (step2_no_frame.to_string(), "POST", "/v1/act", 409, "send step 1 first"),
        (huge, "POST", "/v1/act", 413, "--max-request-mb"),
        (String::new(), "GET", "/v1/act", 405, "takes POST"),
        (String::new(), "GET", "/v1/fold", 404, "/v1/act"),
    ] {
        let (got, v) = http(&addr, method, url, &body, None);
        let msg = v["error"].as_str().unwrap_or_default();
        assert!(got == status && msg.contains(says), "{method} {url}: {got} {v} (expected {status}, '{says}')");
    }
}

#[test]
fn serve_off_loopback_needs_a_token_and_limits_the_rate() {
    let o = Command::new(env!("CARGO_BIN_EXE_foldsformer"))
        .current_dir(root())
        .args(["serve", "--bind", "0.0.0.0:0"])
        .env_remove("FOLDSFORMER_TOKEN")
        .output()
        .unwrap();
    assert!(refused(&o).contains("--token"));
    let token = "0123456789abcdef0123";
    let server = serve(&["--bind", "0.0.0.0:0", "--token", token, "--max-per-minute", "5"]);
    let port = server.addr.rsplit(':').next().unwrap();
    let addr = format!("127.0.0.1:{port}");
    let (status, v) = http(&addr, "GET", "/v1/health", "", None);
    assert_eq!(status, 401, "{v}");
    assert!(v["error"].as_str().unwrap().contains("Authorization: Bearer"));
    let (status, _) = http(&addr, "GET", "/v1/health", "", Some("0123456789abcdef0124"));
    assert_eq!(status, 401);
    // The two refused requests count against the rate too (guessing the token is limited).
    for _ in 0..3 {
        assert_eq!(http(&addr, "GET", "/v1/health", "", Some(token)).0, 200);
    }
    let (status, v) = http(&addr, "GET", "/v1/health", "", Some(token));
    assert_eq!(status, 429, "{v}");
    assert!(v["error"].as_str().unwrap().contains("requests a minute"));
}

/// A real cloth at any pose and size: a 44-particle square turned by 75
/// deg, outside the paper's 50 to 59 particles and 0 to 60 deg. Read as
/// seen, the full model grasps the wrong corner; with `--views canonical`
/// (docs/RESULTS.md#generalisation) `act` grasps the expert's, and `serve`
/// gives the same answer, keeps the client's motion for its step 2, and
/// refuses a step 2 whose step 1 it never saw.
#[test]
fn canonical_views_grasp_a_turned_small_cloth_where_the_expert_would() {
    let dir = tmp("canonical");
    stdout(&foldsformer(&[
        "sim",
        "capture",
        "--task",
        "double-triangle",
        "--cloth",
        "square:44",
        "--rotate-deg",
        "75",
        "--out",
        dir.to_str().unwrap(),
    ]));
    let truth: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("truth.json")).unwrap()).unwrap();
    let cal = path(&dir, "calibration.json");
    let grasp = |views: &str| {
        let a = act_json(&dir, &path(&dir, "depth.png"), &["--calibration", &cal, "--views", views]);
        let pick = dist_mm(xy(&a["pick_base_m"]), xy(&truth["expert_pick_m"]));
        (pick, dist_mm(xy(&a["place_base_m"]), xy(&truth["expert_place_m"])), a)
    };
    let (seen, _, _) = grasp("one");
    let (pick, place, _) = grasp("canonical");
    assert!(seen > 100.0, "read as seen the pick is {seen:.1} mm from the expert's: the other corner");
    assert!(pick < 10.0 && place < 20.0, "canonical: pick {pick:.1} mm, place {place:.1} mm from the expert's");
    // act makes one step a call: a later step cannot have step 1's motion.
    let mut args = vec!["act", "--depth"];
    let (depth, mask) = (path(&dir, "depth.png"), path(&dir, "mask.png"));
    args.extend_from_slice(&[&depth, "--mask", &mask, "--task", "double-triangle", "--step", "2"]);
    args.extend_from_slice(&["--views", "canonical", "--archive", "off"]);
    let err = refused(&foldsformer(&args));
    assert!(err.contains("--views canonical") && err.contains("--step 1"), "{err}");

    let want = act_json(&dir, &depth, &["--intrinsics", "615,615,319.5,239.5", "--views", "canonical"]);
    let server = serve(&["--bind", "127.0.0.1:0", "--views", "canonical"]);
    let mut body = act_request(&dir, "robot");
    let (status, answer) = http(&server.addr, "POST", "/v1/act", &body.to_string(), None);
    assert_eq!(status, 200, "{answer}");
    assert_eq!((&answer["pick"], &answer["place"]), (&want["pick"], &want["place"]), "serve answers as act does");
    body["step"] = 2.into();
    let (status, _) = http(&server.addr, "POST", "/v1/act", &body.to_string(), None);
    assert_eq!(status, 200, "step 2 with step 1's motion kept");
    body["client"] = "another".into();
    let (status, refusal) = http(&server.addr, "POST", "/v1/act", &body.to_string(), None);
    assert_eq!(status, 409, "{refusal}");
    assert!(refusal["error"].as_str().unwrap_or_default().contains("send step 1 first"), "{refusal}");
}
