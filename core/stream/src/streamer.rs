//! `Streamer`: one command's connection to Rerun. Every episode the
//! command runs becomes its own recording (the viewer lists them), all in
//! one `.rrd` file or on one server.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use rerun::sink::{FileSink, LogSink, SinkFlushError};
use rerun::{RecordingStream, RecordingStreamBuilder};

use crate::blueprint::default_blueprint;
use crate::error::StreamError;
use crate::target::Target;

/// The application id every recording of this program carries (the
/// viewer keys blueprints by it).
pub const APP_ID: &str = "foldsformer";

/// The gRPC port `--rerun serve` listens on (Rerun's default).
pub const SERVE_GRPC_PORT: u16 = rerun::DEFAULT_SERVER_PORT;

/// The web viewer's port for `--rerun serve`.
pub const SERVE_WEB_PORT: u16 = 9090;

/// A run id: the command, what it ran, and the time (UTC, to the second).
pub fn run_id(command: &str, what: &str) -> String {
    let secs = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{command}-{what}-{y:04}{m:02}{d:02}-{:02}{:02}{:02}", rem / 3600, rem / 60 % 60, rem % 60)
}

/// One sink shared by every recording of a command.
struct Shared(Arc<dyn LogSink>);

impl LogSink for Shared {
    fn send(&self, msg: rerun::log::LogMsg) {
        self.0.send(msg);
    }
    fn send_all(&self, messages: Vec<rerun::log::LogMsg>) {
        self.0.send_all(messages);
    }
    fn flush_blocking(&self, timeout: Duration) -> Result<(), SinkFlushError> {
        self.0.flush_blocking(timeout)
    }
    fn defers_finalization_to_shutdown(&self) -> bool {
        self.0.defers_finalization_to_shutdown()
    }
}

enum Route {
    Off,
    Shared(Arc<dyn LogSink>),
    Connect(String),
}

/// Where a command's recordings go, open.
pub struct Streamer {
    route: Route,
    run_id: String,
    saved: Option<PathBuf>,
    web: Option<String>,
    // Kept alive while the command runs: dropping it stops the web viewer.
    _web_server: Option<std::sync::Mutex<Box<dyn std::any::Any + Send>>>,
    recordings: AtomicUsize,
}

impl std::fmt::Debug for Streamer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Streamer")
            .field("run_id", &self.run_id)
            .field("saved", &self.saved)
            .field("web", &self.web)
            .finish_non_exhaustive()
    }
}

impl Streamer {
    /// Opens `target` for the run `run_id`; `save` with no path writes
    /// `default_dir/RUN-ID.rrd`.
    pub fn open(target: &Target, run_id: &str, default_dir: &Path) -> Result<Self, StreamError> {
        let mut s = Self {
            route: Route::Off,
            run_id: run_id.to_string(),
            saved: None,
            web: None,
            _web_server: None,
            recordings: AtomicUsize::new(0),
        };
        match target {
            Target::Off => {}
            Target::Save(path) => {
                let path = path.clone().unwrap_or_else(|| default_dir.join(format!("{run_id}.rrd")));
                if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                    std::fs::create_dir_all(dir).map_err(|e| StreamError::Rerun {
                        what: format!("creating {}", dir.display()),
                        why: format!("{e}; choose another folder with --rerun save:PATH"),
                    })?;
                }
                let sink = FileSink::new(&path).map_err(|e| StreamError::Rerun {
                    what: format!("writing {}", path.display()),
                    why: format!("{e}; choose another file with --rerun save:PATH"),
                })?;
                s.route = Route::Shared(Arc::new(sink));
                s.saved = Some(path);
            }
            Target::Spawn => {
                rerun::spawn(&rerun::SpawnOptions::default()).map_err(|e| StreamError::Rerun {
                    what: "starting the viewer".into(),
                    why: format!(
                        "{e}; install it with `pip install rerun-sdk==0.36.3`, or use --rerun save and open the file later"
                    ),
                })?;
                s.route = Route::Connect(rerun::DEFAULT_CONNECT_URL.to_string());
            }
            Target::Connect(url) => {
                if let Some(u) = url {
                    u.parse::<rerun::external::re_uri::ProxyUri>().map_err(|e| StreamError::Target {
                        input: format!("connect:{u}"),
                        why: format!("not a Rerun proxy URL ({e})"),
                    })?;
                }
                s.route = Route::Connect(url.clone().unwrap_or_else(|| rerun::DEFAULT_CONNECT_URL.to_string()));
            }
            Target::Serve => {
                let sink = rerun::grpc_server::GrpcServerSink::new(
                    "127.0.0.1",
                    SERVE_GRPC_PORT,
                    rerun::ServerOptions::default(),
                )
                .map_err(|e| StreamError::Rerun { what: "starting the gRPC server".into(), why: e.to_string() })?;
                let grpc = format!("rerun+http://127.0.0.1:{SERVE_GRPC_PORT}/proxy");
                let server = rerun::serve_web_viewer(rerun::web_viewer::WebViewerConfig {
                    bind_ip: "127.0.0.1".into(),
                    web_port: SERVE_WEB_PORT.into(),
                    connect_to: vec![grpc.clone()],
                    open_browser: false,
                    ..Default::default()
                })
                .map_err(|e| StreamError::Rerun {
                    what: format!("starting the web viewer on port {SERVE_WEB_PORT}"),
                    why: format!("{e}; is another one running?"),
                })?;
                s.web = Some(format!(
                    "{}?url={} (or `rerun --connect {grpc}`)",
                    server.server_url(),
                    grpc.replace('+', "%2B")
                ));
                s._web_server = Some(std::sync::Mutex::new(Box::new(server)));
                s.route = Route::Shared(Arc::new(sink));
            }
        }
        Ok(s)
    }

    /// A disabled streamer (logs nothing).
    pub fn off() -> Self {
        Self {
            route: Route::Off,
            run_id: String::new(),
            saved: None,
            web: None,
            _web_server: None,
            recordings: AtomicUsize::new(0),
        }
    }

    /// Whether anything is logged.
    pub fn is_on(&self) -> bool {
        !matches!(self.route, Route::Off)
    }

    /// The `.rrd` file, for `save`.
    pub fn saved(&self) -> Option<&Path> {
        self.saved.as_deref()
    }

    /// The web viewer's address, for `serve`.
    pub fn web_viewer(&self) -> Option<&str> {
        self.web.as_deref()
    }

    /// How many recordings were started.
    pub fn recordings(&self) -> usize {
        self.recordings.load(Ordering::SeqCst)
    }

    /// A new recording, `RUN-ID/part`, named `name` in the viewer, with the
    /// default blueprint; `None` when off.
    pub fn recording(&self, part: &str, name: &str) -> Result<Option<RecordingStream>, StreamError> {
        let id = if part.is_empty() { self.run_id.clone() } else { format!("{}/{part}", self.run_id) };
        let builder = || {
            RecordingStreamBuilder::new(APP_ID)
                .recording_id(id.clone())
                .recording_name(name)
                .send_properties(true)
                .with_blueprint(default_blueprint())
        };
        let rec = match &self.route {
            Route::Off => return Ok(None),
            Route::Shared(sink) => {
                let rec = builder().buffered().map_err(StreamError::rerun("starting a recording"))?;
                rec.set_sink(Box::new(Shared(sink.clone())));
                rec
            }
            Route::Connect(url) => builder().connect_grpc_opts(url.clone()).map_err(StreamError::rerun(format!(
                "connecting to {url} (is a viewer running? start one with `rerun`)"
            )))?,
        };
        self.recordings.fetch_add(1, Ordering::SeqCst);
        Ok(Some(rec))
    }

    /// Flushes everything written so far (the file is complete on drop).
    pub fn flush(&self) -> Result<(), StreamError> {
        if let Route::Shared(sink) = &self.route {
            sink.flush_blocking(Duration::from_secs(60)).map_err(|e| StreamError::Rerun {
                what: self.saved.as_ref().map_or("flushing".into(), |p| format!("writing {}", p.display())),
                why: e.to_string(),
            })?;
        }
        Ok(())
    }
}
