//! Dropping files on the window in a test, as the browser drops them.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use egui_kittest::Harness;
use foldsformer_gui::Workbench;

/// A file dropped on the window: a name and its bytes, as the browser gives
/// them (or, with an absolute path on disk, as the desktop does).
#[derive(Debug)]
pub struct DroppedBytes {
    pub name: PathBuf,
    pub bytes: Vec<u8>,
}

impl egui::DroppedFile for DroppedBytes {
    fn path(&self) -> &Path {
        &self.name
    }
    fn bytes(&self) -> Result<Vec<u8>, String> {
        Ok(self.bytes.clone())
    }
}

/// Drops the files of `dir` whose names pass `keep` on the window, by bytes.
pub fn drop_files(h: &mut Harness<'static, Workbench>, dir: &Path, keep: impl Fn(&str) -> bool) {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| keep(n))
        .collect();
    names.sort();
    for name in names {
        let bytes = std::fs::read(dir.join(&name)).unwrap();
        h.input_mut().dropped_files.push(Arc::new(DroppedBytes { name: name.into(), bytes }));
    }
    h.run();
}
