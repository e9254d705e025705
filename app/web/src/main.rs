//! The workbench in the browser: the same window (`foldsformer-gui`),
//! simulator and network, compiled to wasm32 and built with trunk:
//!
//!     trunk serve app/web/index.html --release    # http://127.0.0.1:8080
//!
//! The page fetches the shipped demonstrations and model from the served
//! folder (`demos/`, copied next to the page by trunk), hands them to the
//! archive readers (`foldsformer_record::files`), then starts the window.
//! The page's title follows the window's last message, so a script can
//! tell when a job is done.

#[cfg(target_arch = "wasm32")]
mod page;

#[cfg(target_arch = "wasm32")]
fn main() {
    wasm_bindgen_futures::spawn_local(async {
        if let Err(e) = page::start().await {
            page::show_error(&e);
        }
    });
}

#[cfg(not(target_arch = "wasm32"))]
fn main() {
    eprintln!(
        "foldsformer-web is the browser build of the workbench: `trunk serve app/web/index.html --release`, \
         then open http://127.0.0.1:8080 (docs/WORKBENCH.md). On the desktop, run `foldsformer gui`."
    );
    std::process::exit(2);
}
