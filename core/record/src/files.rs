//! Reading files, on the desktop and in the browser. The browser has no
//! file system: the page fetches the files it serves (the shipped
//! demonstrations and model) and `provide`s them here before the app starts,
//! and files the user drops on the window are provided the same way, on
//! the desktop too; the readers of this crate find them by path, before
//! the file system (which the desktop also reads).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

static PROVIDED: Mutex<BTreeMap<PathBuf, Vec<u8>>> = Mutex::new(BTreeMap::new());

/// Whether there is a file system to read after the provided files (the
/// browser has none).
const DISK: bool = cfg!(not(target_arch = "wasm32"));

/// Makes `bytes` the content of `path` for this crate's readers.
pub fn provide(path: &Path, bytes: Vec<u8>) {
    if let Ok(mut files) = PROVIDED.lock() {
        files.insert(path.to_path_buf(), bytes);
    }
}

fn provided<T>(f: impl FnOnce(&BTreeMap<PathBuf, Vec<u8>>) -> T) -> Option<T> {
    PROVIDED.lock().ok().map(|files| f(&files))
}

/// The bytes of the file at `path`.
pub fn read(path: &Path) -> std::io::Result<Vec<u8>> {
    if let Some(bytes) = provided(|f| f.get(path).cloned()).flatten() {
        return Ok(bytes);
    }
    #[cfg(target_arch = "wasm32")]
    return Err(std::io::Error::new(
        std::io::ErrorKind::NotFound,
        "not among the files this page fetched or was given",
    ));
    #[cfg(not(target_arch = "wasm32"))]
    std::fs::read(path)
}

/// The file at `path` as text.
pub fn read_to_string(path: &Path) -> std::io::Result<String> {
    String::from_utf8(read(path)?).map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e))
}

/// Whether a file or a folder is at `path` (a provided folder is a prefix
/// of provided files).
pub fn exists(path: &Path) -> bool {
    provided(|f| f.keys().any(|k| k.starts_with(path))).unwrap_or(false) || (DISK && path.exists())
}

/// Whether `path` is a folder.
pub fn is_dir(path: &Path) -> bool {
    provided(|f| f.keys().any(|k| k != path && k.starts_with(path))).unwrap_or(false) || (DISK && path.is_dir())
}

/// What is in the folder `path`, files and folders, sorted.
pub fn list(path: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut out: Vec<PathBuf> = provided(|f| {
        f.keys()
            .filter_map(|k| {
                let rest = k.strip_prefix(path).ok()?;
                let first = rest.components().next()?;
                Some(path.join(first))
            })
            .collect()
    })
    .unwrap_or_default();
    if DISK && path.is_dir() {
        for e in std::fs::read_dir(path)? {
            out.push(e?.path());
        }
    }
    if out.is_empty() && !is_dir(path) {
        return Err(std::io::Error::new(std::io::ErrorKind::NotFound, "no such folder"));
    }
    out.sort();
    out.dedup();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn provided_files_are_read_and_listed_before_the_disk() {
        let dir = Path::new("<provided test folder>");
        provide(&dir.join("b.mcap"), b"bee".to_vec());
        provide(&dir.join("a.json"), b"{}".to_vec());
        provide(&dir.join("sub/c.txt"), b"c".to_vec());
        assert!(is_dir(dir) && exists(dir) && exists(&dir.join("a.json")));
        assert!(!is_dir(&dir.join("a.json")));
        assert_eq!(read(&dir.join("b.mcap")).unwrap(), b"bee");
        assert_eq!(read_to_string(&dir.join("a.json")).unwrap(), "{}");
        assert_eq!(list(dir).unwrap(), vec![dir.join("a.json"), dir.join("b.mcap"), dir.join("sub")]);
        assert!(list(Path::new("<no such provided folder>")).is_err());
        assert!(read(&dir.join("missing")).is_err());
    }
}
