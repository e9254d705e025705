//! The page: fetch the shipped files, then run the workbench on the canvas.

use eframe::wasm_bindgen::JsCast;
use foldsformer_gui::Workbench;
use foldsformer_gui::app::Paths;
use foldsformer_sim::Task;
use wasm_bindgen_futures::JsFuture;

/// The canvas the page draws on (index.html).
const CANVAS_ID: &str = "workbench";

/// Fetches `url` (relative to the page).
async fn fetch(window: &web_sys::Window, url: &str) -> Result<Vec<u8>, String> {
    let response = JsFuture::from(window.fetch_with_str(url)).await.map_err(|e| format!("{url}: {e:?}"))?;
    let response: web_sys::Response = response.dyn_into().map_err(|_| format!("{url}: not an HTTP response"))?;
    if !response.ok() {
        return Err(format!("{url}: HTTP {}", response.status()));
    }
    let buffer = response.array_buffer().map_err(|e| format!("{url}: {e:?}"))?;
    let buffer = JsFuture::from(buffer).await.map_err(|e| format!("{url}: {e:?}"))?;
    Ok(js_sys::Uint8Array::new(&buffer).to_vec())
}

/// Fetches the shipped demonstrations and the model's state and weights;
/// what is missing is left out (the window says so when it is asked for).
async fn fetch_shipped(window: &web_sys::Window, paths: &Paths) -> Vec<String> {
    let mut missing = Vec::new();
    let mut get = async |path: &std::path::Path| match fetch(window, &path.display().to_string()).await {
        Ok(bytes) => Some(bytes),
        Err(e) => {
            missing.push(e);
            None
        }
    };
    let provide = foldsformer_record::files::provide;
    for task in Task::ALL {
        let path = paths.demos.join(task.name()).join("demo.mcap");
        if let Some(bytes) = get(&path).await {
            provide(&path, bytes);
        }
    }
    let state = paths.model.join("checkpoint.json");
    if let Some(bytes) = get(&state).await {
        // The state names the step, so the weights' file.
        let step = serde_json::from_slice::<serde_json::Value>(&bytes).ok().and_then(|v| v["step"].as_u64());
        provide(&state, bytes);
        if let Some(step) = step {
            let weights = paths.model.join(foldsformer_record::checkpoint::weights_file(step));
            if let Some(bytes) = get(&weights).await {
                provide(&weights, bytes);
            }
        }
    }
    missing
}

/// The workbench, with the page's title kept to its last message.
struct Page {
    workbench: Workbench,
    title: String,
}

impl eframe::App for Page {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.workbench.show(ui);
        let (message, error) = self.workbench.status();
        let title = match error {
            Some(e) => format!("Foldsformer workbench: error: {e}"),
            None => format!("Foldsformer workbench: {message}"),
        };
        if title != self.title {
            if let Some(doc) = web_sys::window().and_then(|w| w.document()) {
                doc.set_title(&title);
            }
            self.title = title;
        }
    }
}

/// Fetches the files and starts the window.
pub async fn start() -> Result<(), String> {
    let window = web_sys::window().ok_or("no browser window")?;
    let document = window.document().ok_or("no document")?;
    let paths = Paths { demos: "demos".into(), model: "demos/model".into(), recordings: None };
    let missing = fetch_shipped(&window, &paths).await;
    for m in &missing {
        web_sys::console::warn_1(&format!("not fetched: {m}").into());
    }
    let canvas = document
        .get_element_by_id(CANVAS_ID)
        .ok_or(format!("the page has no canvas #{CANVAS_ID}"))?
        .dyn_into::<web_sys::HtmlCanvasElement>()
        .map_err(|_| format!("#{CANVAS_ID} is not a canvas"))?;
    eframe::WebRunner::new()
        .start(
            canvas,
            eframe::WebOptions::default(),
            Box::new(move |cc| {
                let ctx = cc.egui_ctx.clone();
                let workbench = Workbench::new(paths, move || ctx.request_repaint())?;
                Ok(Box::new(Page { workbench, title: String::new() }))
            }),
        )
        .await
        .map_err(|e| format!("the window did not start: {e:?}"))
}

/// Writes `message` into the page (when the window could not start).
pub fn show_error(message: &str) {
    if let Some(doc) = web_sys::window().and_then(|w| w.document()) {
        doc.set_title(&format!("Foldsformer workbench: error: {message}"));
        if let Some(body) = doc.body() {
            body.set_inner_html(&format!("<p style=\"color:#e44;font:16px sans-serif\">{message}</p>"));
        }
    }
}
