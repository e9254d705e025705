//! `foldsformer serve`: the policy as an HTTP server for a robot's loop.
//! A client POSTs a depth capture as JSON to `/v1/act` and gets back what
//! `act --json` prints. Each client (the request's `client` name) keeps its
//! own demonstration encoding and, if it asks (`keep_frame`), the table
//! frame of its first step, so later steps see the cloth as the
//! simulator's fixed camera would. docs/ROBOT.md has the protocol;
//! tools/robot/client.py is a client to copy.

use std::collections::{BTreeMap, VecDeque};
use std::io::Read;
use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use base64::Engine;
use clap::Args;
use foldsformer_lab::policies::Learned;
use foldsformer_lab::{Capture, CapturePolicy, LabError, TablePlane};
use foldsformer_record::capture::{
    depth_from_bytes, depth_of_metres, depth_of_units, le_f32s, le_u16s, mask_from_bytes,
};
use foldsformer_sim::{Intrinsics, Task};
use nalgebra::Isometry3;
use serde::Deserialize;

#[derive(Debug, Args)]
pub struct ServeArgs {
    /// The address to listen on; any but a loopback one needs --token.
    #[arg(long, default_value = "127.0.0.1:8765")]
    bind: SocketAddr,
    /// The token every request must carry (`Authorization: Bearer TOKEN`); required off loopback.
    #[arg(long, env = "FOLDSFORMER_TOKEN", hide_env_values = true)]
    token: Option<String>,
    /// A checkpoint: a run folder of `foldsformer train` [default: demos/model].
    #[arg(long)]
    checkpoint: Option<PathBuf>,
    /// The folder of the general demonstrations, one per task [default: demos].
    #[arg(long, default_value = "demos")]
    demos: PathBuf,
    /// The largest request body (MB).
    #[arg(long, default_value_t = 16.0)]
    max_request_mb: f64,
    /// Requests a minute from one address, at most.
    #[arg(long, default_value_t = 600)]
    max_per_minute: usize,
    /// Requests answered at once (threads).
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Clients whose state is kept; the least recently seen is forgotten past this.
    #[arg(long, default_value_t = 64)]
    max_clients: usize,
    /// Which views of the network view the network reads (as `eval --views`): `one` (the
    /// paper's) or ours. `quarter` and `canonical` choose their motion on a client's step 1 and
    /// keep it for its later steps (with `keep_frame` the cloth stays where it was chosen).
    #[arg(long, default_value = "one")]
    views: foldsformer_lab::Views,
}

/// A client's name and the task it folds.
type SessionKey = (String, &'static str);

/// Each client's state, and when it was last seen.
type Sessions = BTreeMap<SessionKey, (Instant, Arc<Mutex<Session>>)>;

/// One client's state: its policy (with the demonstration's encoding) and table frame.
struct Session {
    policy: CapturePolicy,
    frame: Option<Isometry3<f64>>,
}

struct Server {
    model: Arc<foldsformer_policy::Foldsformer>,
    name: String,
    demos: PathBuf,
    token: Option<String>,
    max_body: usize,
    max_per_minute: usize,
    max_clients: usize,
    reading: foldsformer_lab::Reading,
    sessions: Mutex<Sessions>,
    demo_cache: Mutex<BTreeMap<&'static str, foldsformer_lab::Demonstration>>,
    recent: Mutex<BTreeMap<IpAddr, VecDeque<Instant>>>,
}

/// An answer that is not a success: its HTTP status and message.
#[derive(Debug)]
struct Refusal(u16, String);

fn refuse(status: u16, why: impl Into<String>) -> Refusal {
    Refusal(status, why.into())
}

/// `/v1/act`'s request (docs/ROBOT.md#serve).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ActRequest {
    /// Whose state to use [default: "default"].
    #[serde(default)]
    client: Option<String>,
    /// The task [default: all-corners-inward].
    #[serde(default)]
    task: Option<String>,
    /// The step, from 1 [1].
    #[serde(default)]
    step: Option<usize>,
    /// The camera: fx, fy, cx, cy (px).
    intrinsics: IntrinsicsJson,
    /// The depth image.
    depth: ImageJson,
    /// The cloth mask, the depth image's size.
    mask: ImageJson,
    /// The table plane in the camera frame [fitted].
    #[serde(default)]
    table_plane: Option<TablePlane>,
    /// Keep the table frame of this client's first step for the later ones [false].
    #[serde(default)]
    keep_frame: bool,
    /// A robot's base frame from the camera frame (4 x 4, row-major, m).
    #[serde(default)]
    base_from_camera: Option<[[f64; 4]; 4]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct IntrinsicsJson {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
}

/// An image in a request: a PNG's bytes, or raw little-endian values.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ImageJson {
    /// A PNG file's bytes, base64 (depth: 16-bit grey, millimetres; mask: non-zero on the cloth).
    #[serde(default)]
    png_base64: Option<String>,
    /// Raw values, base64, row-major: with `format`, `width` and `height`.
    #[serde(default)]
    data_base64: Option<String>,
    /// `u16_mm` or `f32_m` (depth), `u8` (mask).
    #[serde(default)]
    format: Option<String>,
    #[serde(default)]
    width: Option<u32>,
    #[serde(default)]
    height: Option<u32>,
}

fn decode_base64(field: &str, text: &str) -> Result<Vec<u8>, Refusal> {
    base64::engine::general_purpose::STANDARD
        .decode(text.trim())
        .map_err(|e| refuse(400, format!("{field}: not base64 ({e})")))
}

impl ImageJson {
    /// A depth image (m).
    fn depth(&self) -> Result<(u32, u32, Vec<f32>), Refusal> {
        match (&self.png_base64, &self.data_base64) {
            (Some(png), None) => {
                let bytes = decode_base64("depth.png_base64", png)?;
                let d = depth_from_bytes(&bytes, false, 0.001).map_err(|why| refuse(400, format!("depth: {why}")))?;
                Ok((d.width_px, d.height_px, d.depth_m))
            }
            (None, Some(_)) => {
                let (w, h, format) = self.raw_header("depth")?;
                let per_value = match format {
                    "u16_mm" => 2,
                    "f32_m" => 4,
                    other => return Err(refuse(400, format!("depth.format {other}: give u16_mm or f32_m"))),
                };
                let bytes = self.raw_bytes("depth", w, h, per_value)?;
                let values: Vec<f32> = if per_value == 2 {
                    le_u16s(&bytes).map(|d| depth_of_units(d, 0.001)).collect()
                } else {
                    le_f32s(&bytes).map(depth_of_metres).collect()
                };
                Ok((w, h, values))
            }
            _ => Err(refuse(400, "depth: give exactly one of png_base64 and data_base64")),
        }
    }

    /// A cloth mask.
    fn mask(&self) -> Result<(u32, u32, Vec<bool>), Refusal> {
        match (&self.png_base64, &self.data_base64) {
            (Some(png), None) => {
                let bytes = decode_base64("mask.png_base64", png)?;
                mask_from_bytes(&bytes, false).map_err(|why| refuse(400, format!("mask: {why}")))
            }
            (None, Some(_)) => {
                let (w, h, format) = self.raw_header("mask")?;
                if format != "u8" {
                    return Err(refuse(400, format!("mask.format {format}: give u8")));
                }
                let bytes = self.raw_bytes("mask", w, h, 1)?;
                Ok((w, h, bytes.iter().map(|&b| b != 0).collect()))
            }
            _ => Err(refuse(400, "mask: give exactly one of png_base64 and data_base64")),
        }
    }

    /// The size and format of raw values.
    fn raw_header(&self, field: &str) -> Result<(u32, u32, &str), Refusal> {
        let (Some(w), Some(h), Some(format)) = (self.width, self.height, self.format.as_deref()) else {
            return Err(refuse(400, format!("{field}: data_base64 needs format, width and height")));
        };
        Ok((w, h, format))
    }

    /// The raw bytes, which must hold `w` x `h` values of `per_value` bytes.
    fn raw_bytes(&self, field: &str, w: u32, h: u32, per_value: usize) -> Result<Vec<u8>, Refusal> {
        let bytes = decode_base64(&format!("{field}.data_base64"), self.data_base64.as_deref().unwrap_or(""))?;
        if bytes.len() != w as usize * h as usize * per_value {
            return Err(refuse(
                400,
                format!("{field}: {} bytes do not hold {w} x {h} values of its format; they must match", bytes.len()),
            ));
        }
        Ok(bytes)
    }
}

impl Server {
    fn authorised(&self, request: &tiny_http::Request) -> bool {
        let Some(token) = &self.token else { return true };
        let given = request
            .headers()
            .iter()
            .find(|h| h.field.equiv("Authorization"))
            .and_then(|h| h.value.as_str().strip_prefix("Bearer "))
            .unwrap_or("");
        // The same time whatever the first differing byte.
        given.len() == token.len() && given.bytes().zip(token.bytes()).fold(0u8, |acc, (a, b)| acc | (a ^ b)) == 0
    }

    /// Whether `ip` may make another request now; otherwise the seconds to wait.
    fn admit(&self, ip: IpAddr) -> Result<(), u64> {
        let mut recent = self.recent.lock().unwrap_or_else(|p| p.into_inner());
        let now = Instant::now();
        let times = recent.entry(ip).or_default();
        while times.front().is_some_and(|t| now.duration_since(*t) > Duration::from_secs(60)) {
            times.pop_front();
        }
        if times.len() >= self.max_per_minute {
            let wait = times.front().map_or(60, |t| 60u64.saturating_sub(now.duration_since(*t).as_secs()));
            return Err(wait.max(1));
        }
        times.push_back(now);
        // Addresses idle for a minute are forgotten (the map stays small).
        if recent.len() > 1024 {
            recent.retain(|_, t| t.back().is_some_and(|last| now.duration_since(*last) <= Duration::from_secs(60)));
        }
        Ok(())
    }

    /// The demonstration of `task`, read once.
    fn demo(&self, task: Task) -> Result<foldsformer_lab::Demonstration, Refusal> {
        if let Some(d) = self.demo_cache.lock().unwrap_or_else(|p| p.into_inner()).get(task.name()) {
            return Ok(d.clone());
        }
        let demo = foldsformer_record::read_demo(&self.demos.join(task.name()))
            .map_err(|e| refuse(500, format!("the server's demonstration of {task} cannot be read: {e}")))?;
        self.demo_cache.lock().unwrap_or_else(|p| p.into_inner()).insert(task.name(), demo.clone());
        Ok(demo)
    }

    /// The client's state for `task`, made on its first request (outside
    /// the map's lock, so other clients are not held up).
    fn session(&self, client: &str, task: Task) -> Result<Arc<Mutex<Session>>, Refusal> {
        let key = (client.to_string(), task.name());
        if let Some((seen, s)) = self.sessions.lock().unwrap_or_else(|p| p.into_inner()).get_mut(&key) {
            *seen = Instant::now();
            return Ok(s.clone());
        }
        let mut learned = Learned::new(self.model.clone(), self.name.clone());
        learned.set_reading(self.reading);
        let policy = CapturePolicy::new(learned, self.demo(task)?);
        let fresh = Arc::new(Mutex::new(Session { policy, frame: None }));
        let mut sessions = self.sessions.lock().unwrap_or_else(|p| p.into_inner());
        if !sessions.contains_key(&key)
            && sessions.len() >= self.max_clients
            && let Some(oldest) = sessions.iter().min_by_key(|(_, (seen, _))| *seen).map(|(k, _)| k.clone())
        {
            sessions.remove(&oldest);
        }
        let (_, s) = sessions.entry(key).or_insert((Instant::now(), fresh));
        Ok(s.clone())
    }

    fn act(&self, body: &[u8]) -> Result<String, Refusal> {
        let req: ActRequest = serde_json::from_slice(body)
            .map_err(|e| refuse(400, format!("the request is not an act request ({e}); docs/ROBOT.md#serve")))?;
        let task: Task = match &req.task {
            Some(t) => t.parse().map_err(|e: foldsformer_sim::SimError| refuse(400, format!("task: {e}")))?,
            None => crate::act_cmd::DEFAULT_TASK,
        };
        let client = req.client.clone().unwrap_or_else(|| "default".into());
        if client.len() > 128 {
            return Err(refuse(400, "client: a name of at most 128 bytes"));
        }
        let (w, h, depth) = req.depth.depth()?;
        let (mw, mh, mask) = req.mask.mask()?;
        if (mw, mh) != (w, h) {
            return Err(refuse(400, format!("mask: it is {mw} x {mh}, the depth image {w} x {h}; they must match")));
        }
        let k = req.intrinsics;
        let intrinsics = Intrinsics { width_px: w, height_px: h, fx: k.fx, fy: k.fy, cx: k.cx, cy: k.cy };
        intrinsics.check().map_err(|e| refuse(400, format!("intrinsics: {e}")))?;
        let plane = req
            .table_plane
            .map(|p| TablePlane::new(p.normal, p.height_m))
            .transpose()
            .map_err(|e| refuse(400, format!("table_plane: {e}")))?;
        let base = req
            .base_from_camera
            .as_ref()
            .map(foldsformer_lab::capture::isometry_of)
            .transpose()
            .map_err(|e| refuse(400, e.to_string()))?;
        let capture = Capture { intrinsics, depth_m: &depth, mask: &mask };
        let session = self.session(&client, task)?;
        let mut s = session.lock().unwrap_or_else(|p| p.into_inner());
        let step = req.step.unwrap_or(1);
        let frame = if req.keep_frame && step > 1 {
            Some(s.frame.ok_or_else(|| {
                refuse(
                    409,
                    format!(
                        "keep_frame: no table frame is kept for client {client} and {task} (its step 1 was not seen \
                         since the server started, or the client was forgotten): send step 1 first, or keep_frame false"
                    ),
                )
            })?)
        } else {
            None
        };
        if step > 1 && self.reading.views.keeps_a_motion() && s.policy.policy.kept_motion().is_none() {
            return Err(refuse(
                409,
                format!(
                    "--views {}: no motion is kept for client {client} and {task} (its step 1 was not seen since \
                     the server started, or the client was forgotten): send step 1 first",
                    self.reading.views
                ),
            ));
        }
        let (answer, view, _) =
            s.policy.act(&capture, step, plane, frame.as_ref(), base.as_ref()).map_err(|e| match e {
                LabError::Capture { .. } => refuse(422, e.to_string()),
                e => refuse(500, e.to_string()),
            })?;
        if req.keep_frame && (step == 1 || s.frame.is_none()) {
            s.frame = Some(view.camera_from_table);
        }
        serde_json::to_string(&answer).map_err(|e| refuse(500, e.to_string()))
    }

    fn forget(&self, body: &[u8]) -> Result<String, Refusal> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Reset {
            #[serde(default)]
            client: Option<String>,
        }
        let r: Reset = serde_json::from_slice(body)
            .map_err(|e| refuse(400, format!("the request is not a reset request ({e}): {{\"client\": NAME}}")))?;
        let client = r.client.unwrap_or_else(|| "default".into());
        let mut sessions = self.sessions.lock().unwrap_or_else(|p| p.into_inner());
        let before = sessions.len();
        sessions.retain(|(c, _), _| *c != client);
        Ok(serde_json::json!({ "client": client, "forgotten": before - sessions.len() }).to_string())
    }

    fn handle(&self, request: &mut tiny_http::Request) -> Result<String, Refusal> {
        let ip = request.remote_addr().map_or(IpAddr::from([127, 0, 0, 1]), SocketAddr::ip);
        // The rate first, so that guessing the token is limited too.
        if let Err(wait) = self.admit(ip) {
            return Err(refuse(429, format!("more than {} requests a minute: wait {wait} s", self.max_per_minute)));
        }
        if !self.authorised(request) {
            return Err(refuse(401, "missing or wrong token: send the header `Authorization: Bearer TOKEN`"));
        }
        let url = request.url().split('?').next().unwrap_or("").to_string();
        let method = request.method().clone();
        let post = matches!(method, tiny_http::Method::Post);
        match (url.as_str(), post) {
            ("/v1/health", false) => Ok(serde_json::json!({
                "ok": true,
                "model": self.name,
                "tasks": Task::ALL.iter().filter(|t| self.demos.join(t.name()).is_dir()).map(|t| t.name()).collect::<Vec<_>>(),
            })
            .to_string()),
            ("/v1/act" | "/v1/reset", true) => {
                if request.body_length().is_some_and(|n| n > self.max_body) {
                    return Err(refuse(413, format!("the request is over {} bytes (--max-request-mb)", self.max_body)));
                }
                let mut body = Vec::new();
                request
                    .as_reader()
                    .take(self.max_body as u64 + 1)
                    .read_to_end(&mut body)
                    .map_err(|e| refuse(400, format!("cannot read the request: {e}")))?;
                if body.len() > self.max_body {
                    return Err(refuse(413, format!("the request is over {} bytes (--max-request-mb)", self.max_body)));
                }
                if url == "/v1/act" { self.act(&body) } else { self.forget(&body) }
            }
            ("/v1/act" | "/v1/reset", false) | ("/v1/health", true) => {
                Err(refuse(405, format!("{url} takes {}", if url == "/v1/health" { "GET" } else { "POST" })))
            }
            _ => Err(refuse(404, format!("no {url} here: the server answers GET /v1/health, POST /v1/act, POST /v1/reset"))),
        }
    }
}

fn respond(request: tiny_http::Request, status: u16, body: String) {
    let json = tiny_http::Header::from_bytes("Content-Type", "application/json").ok();
    let mut response = tiny_http::Response::from_string(body).with_status_code(status);
    if let Some(h) = json {
        response = response.with_header(h);
    }
    // A client that went away is not the server's error.
    let _ = request.respond(response);
}

pub fn run(args: ServeArgs) -> Result<()> {
    let loopback = args.bind.ip().is_loopback();
    match &args.token {
        None if !loopback => bail!(
            "--bind {}: a server off loopback answers anyone who can reach it; give --token TOKEN (or \
             FOLDSFORMER_TOKEN) and send it as `Authorization: Bearer TOKEN`",
            args.bind
        ),
        Some(t) if t.len() < 16 => bail!("--token: use at least 16 characters (a random one: `openssl rand -hex 16`)"),
        _ => {}
    }
    if !(args.max_request_mb.is_finite() && args.max_request_mb > 0.0)
        || args.threads == 0
        || args.max_clients == 0
        || args.max_per_minute == 0
    {
        bail!("--max-request-mb, --threads, --max-clients and --max-per-minute must be positive");
    }
    let policy_args = crate::act_cmd::PolicyArgs { task: None, demo: None, checkpoint: args.checkpoint.clone() };
    let (model, name) = policy_args.load_model()?;
    if !args.demos.is_dir() {
        bail!(
            "--demos {}: no such folder (run from the repository's root, or give the demonstrations' folder)",
            args.demos.display()
        );
    }
    let http = tiny_http::Server::http(args.bind)
        .map_err(|e| anyhow::anyhow!("--bind {}: cannot listen there ({e}); choose another port", args.bind))?;
    let addr = http.server_addr().to_ip().context("the server has no IP address")?;
    let server = Arc::new(Server {
        model,
        name: name.clone(),
        demos: args.demos.clone(),
        token: args.token.clone(),
        max_body: (args.max_request_mb * 1e6) as usize,
        max_per_minute: args.max_per_minute,
        max_clients: args.max_clients,
        reading: foldsformer_lab::Reading { views: args.views, ..foldsformer_lab::Reading::default() },
        sessions: Mutex::new(BTreeMap::new()),
        demo_cache: Mutex::new(BTreeMap::new()),
        recent: Mutex::new(BTreeMap::new()),
    });
    say!(
        "serving {name} on http://{addr} ({}; {} threads): POST /v1/act, POST /v1/reset, GET /v1/health (docs/ROBOT.md#serve)",
        if args.token.is_some() { "token required" } else { "loopback only, no token" },
        args.threads
    );
    let http = Arc::new(http);
    let workers: Vec<_> = (0..args.threads)
        .map(|_| {
            let (http, server) = (http.clone(), server.clone());
            std::thread::spawn(move || {
                while let Ok(mut request) = http.recv() {
                    let started = Instant::now();
                    let (status, body) = match server.handle(&mut request) {
                        Ok(body) => (200, body),
                        Err(Refusal(status, why)) => (status, serde_json::json!({ "error": why }).to_string()),
                    };
                    eprintln!(
                        "{} {} {} -> {status} in {:.1} ms",
                        request.remote_addr().map_or("?".into(), |a| a.to_string()),
                        request.method(),
                        request.url(),
                        started.elapsed().as_secs_f64() * 1000.0
                    );
                    respond(request, status, body);
                }
            })
        })
        .collect();
    for w in workers {
        let _ = w.join();
    }
    Ok(())
}
