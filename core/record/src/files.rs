//! Reading files, on the desktop and in the browser. The desktop reads the
//! file system; the browser has none, so the page fetches the files it
//! serves (the shipped demonstrations and model) and `provide`s them here
//! before the app starts, and the readers of this crate find them by path.

use std::path::Path;

#[cfg(target_arch = "wasm32")]
use std::collections::BTreeMap;
#[cfg(target_arch = "wasm32")]
use std::path::PathBuf;
#[cfg(target_arch = "wasm32")]
use std::sync::Mutex;

#[cfg(target_arch = "wasm32")]
static PROVIDED: Mutex<BTreeMap<PathBuf, Vec<u8>>> = Mutex::new(BTreeMap::new());

/// Makes `bytes` the content of `path` for this crate's readers (the
/// browser's stand-in for a file system; a no-op on the desktop).
pub fn provide(path: &Path, bytes: Vec<u8>) {
    #[cfg(target_arch = "wasm32")]
    if let Ok(mut files) = PROVIDED.lock() {
        files.insert(path.to_path_buf(), bytes);
    }
    #[cfg(not(target_arch = "wasm32"))]
    let _ = (path, bytes);
}

/// The bytes of the file at `path`.
pub fn read(path: &Path) -> std::io::Result<Vec<u8>> {
    #[cfg(target_arch = "wasm32")]
    return PROVIDED
        .lock()
        .ok()
        .and_then(|f| f.get(path).cloned())
        .ok_or_else(|| std::io::Error::new(std::io::ErrorKind::NotFound, "not among the files this page fetched"));
    #[cfg(not(target_arch = "wasm32"))]
    std::fs::read(path)
}

/// The file at `path` as text.
pub fn read_to_string(path: &Path) -> std::io::Result<String> {
    String::from_utf8(read(path)?).map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e))
}

/// Whether a file (or, on the desktop, a folder) is at `path`.
pub fn exists(path: &Path) -> bool {
    #[cfg(target_arch = "wasm32")]
    return PROVIDED.lock().is_ok_and(|f| f.contains_key(path) || f.keys().any(|k| k.starts_with(path)));
    #[cfg(not(target_arch = "wasm32"))]
    path.exists()
}

/// Whether `path` is a folder (in the browser: a prefix of provided files).
pub fn is_dir(path: &Path) -> bool {
    #[cfg(target_arch = "wasm32")]
    return PROVIDED.lock().is_ok_and(|f| f.keys().any(|k| k != path && k.starts_with(path)));
    #[cfg(not(target_arch = "wasm32"))]
    path.is_dir()
}
