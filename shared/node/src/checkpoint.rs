//! Where a stage keeps what a restart of it resumes from: a file in the run's output folder
//! (`.NAME.resume`, removed when a run starts), replaced atomically, so a process killed at
//! any instant leaves the last complete one. (A topic with history would not do: iceoryx2
//! keeps a topic's history in its publisher's memory, which dies with the process.)

use crate::run::RunSpec;
use serde::{Serialize, de::DeserializeOwned};
use std::path::{Path, PathBuf};

/// The file of process `name`'s checkpoint.
pub fn path(spec: &RunSpec, name: &str) -> PathBuf {
    spec.out.dir.join(format!(".{name}.resume"))
}

/// Write `value` to `path` (a temporary file renamed over it). Errors are the caller's to
/// count: a checkpoint that could not be written only makes a restart start afresh.
pub fn write<T: Serialize>(path: &Path, value: &T) -> std::io::Result<()> {
    let bytes = bincode::serde::encode_to_vec(value, bincode::config::standard())
        .map_err(|e| std::io::Error::other(e.to_string()))?;
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path)
}

/// The checkpoint at `path`: `Ok(None)` when there is none, an error when it is there but
/// unreadable (said by the caller, who then starts afresh).
pub fn read<T: DeserializeOwned>(path: &Path) -> Result<Option<T>, String> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(format!("{}: {e}", path.display())),
    };
    bincode::serde::decode_from_slice(&bytes, bincode::config::standard())
        .map(|(v, _)| Some(v))
        .map_err(|e| format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_checkpoint_reads_back_and_a_broken_one_is_an_error_not_a_panic() {
        let dir = std::env::temp_dir().join(format!("strapnav-checkpoint-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(".x.resume");
        assert_eq!(read::<Vec<f64>>(&p), Ok(None));
        write(&p, &vec![1.0, 2.5]).unwrap();
        assert_eq!(read::<Vec<f64>>(&p), Ok(Some(vec![1.0, 2.5])));
        std::fs::write(&p, [0xff, 0xff, 0xff]).unwrap();
        assert!(read::<Vec<f64>>(&p).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
