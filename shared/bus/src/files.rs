//! A run's files in shared memory and its iceoryx2 root folder.

use super::*;

/// Remove a finished run's files: `/dev/shm/<prefix>*` and its root folder. Call only when
/// every process of the run has exited.
pub fn remove_run_files(bc: &BusConfig) -> std::io::Result<usize> {
    let mut removed = 0;
    if let Ok(dir) = std::fs::read_dir("/dev/shm") {
        for e in dir.flatten() {
            if e.file_name().to_string_lossy().starts_with(&bc.prefix) {
                std::fs::remove_file(e.path())?;
                removed += 1;
            }
        }
    }
    if StdPath::new(&bc.root).exists() {
        std::fs::remove_dir_all(&bc.root)?;
        removed += 1;
    }
    Ok(removed)
}

/// The run's leftover files (for tests): `/dev/shm/<prefix>*` and the root folder if present.
pub fn run_files(bc: &BusConfig) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Ok(dir) = std::fs::read_dir("/dev/shm") {
        for e in dir.flatten() {
            if e.file_name().to_string_lossy().starts_with(&bc.prefix) {
                out.push(e.path());
            }
        }
    }
    if StdPath::new(&bc.root).exists() {
        out.push(bc.root.clone());
    }
    out
}
