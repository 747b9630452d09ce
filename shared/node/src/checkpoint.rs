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

/// Where a checkpoint is written before it is renamed over `path`: `.NAME.resume.tmp` (a
/// process killed mid-write leaves only this, removed with the checkpoints when a run starts).
pub fn temporary(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".tmp");
    path.with_file_name(name)
}

/// Write `value` to `path` (a temporary file renamed over it). Errors are the caller's to
/// count: a checkpoint that could not be written only makes a restart start afresh.
pub fn write<T: Serialize>(path: &Path, value: &T) -> std::io::Result<()> {
    let bytes = bincode::serde::encode_to_vec(value, bincode::config::standard())
        .map_err(|e| std::io::Error::other(e.to_string()))?;
    let tmp = temporary(path);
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

/// A restart: resume with `resume` from process `name`'s checkpoint when there is one, and say
/// so (or why it starts afresh). `t_ns` tells the checkpoint's event time.
pub fn resume_from<T: DeserializeOwned, E: std::fmt::Display>(
    path: &Path,
    name: &str,
    t_ns: impl Fn(&T) -> i64,
    resume: impl FnOnce(&T) -> Result<(), E>,
) {
    match read::<T>(path) {
        Ok(Some(c)) => match resume(&c) {
            Ok(()) => tracing::warn!(
                "{name}: restarted: resuming from the checkpoint at t = {:.2} s (not starting afresh)",
                t_ns(&c) as f64 / 1e9
            ),
            Err(e) => tracing::warn!("{name}: the checkpoint cannot be resumed from ({e}): starting afresh"),
        },
        Ok(None) => {}
        Err(e) => tracing::warn!("{name}: unreadable checkpoint ({e}): starting afresh"),
    }
}

/// Writes a process's checkpoint at most once per `every_ns` of event time; a failure is
/// said once and counted (it only makes a restart start afresh). Off in a replay.
pub struct Writer {
    path: PathBuf,
    name: String,
    every_ns: i64,
    last_ns: i64,
    /// a live run: checkpoints are written (a replay is deterministic: run it again instead)
    live: bool,
    pub errors: u64,
}

impl Writer {
    pub fn new(path: PathBuf, name: &str, every_ns: i64) -> Self {
        Self { path, name: name.to_string(), every_ns, last_ns: i64::MIN, live: true, errors: 0 }
    }

    /// Process `name`'s checkpoint in `spec`'s run: live, a restart first resumes from the one
    /// there (with `resume`; `t_ns` tells its time) and the writer writes them; in a replay
    /// (`--fast`) neither.
    pub fn open<T: DeserializeOwned, E: std::fmt::Display>(
        spec: &RunSpec,
        name: &str,
        every_ns: i64,
        t_ns: impl Fn(&T) -> i64,
        resume: impl FnOnce(&T) -> Result<(), E>,
    ) -> Self {
        let live = !spec.timing.fast;
        let p = path(spec, name);
        if live {
            resume_from(&p, name, t_ns, resume);
        }
        Self { live, ..Self::new(p, name, every_ns) }
    }

    /// At event time `t_ns`: write what `value` gives if the last write is `every_ns` old.
    pub fn offer<T: Serialize>(&mut self, t_ns: i64, value: impl FnOnce() -> Option<T>) {
        if !self.live || t_ns.saturating_sub(self.last_ns) < self.every_ns {
            return;
        }
        self.write_now(t_ns, value);
    }

    /// Write what `value` gives now (a change a restart must not miss), at event time `t_ns`.
    pub fn write_now<T: Serialize>(&mut self, t_ns: i64, value: impl FnOnce() -> Option<T>) {
        if !self.live {
            return;
        }
        let Some(v) = value() else { return };
        self.last_ns = t_ns;
        if let Err(e) = write(&self.path, &v) {
            self.errors += 1;
            if self.errors == 1 {
                tracing::warn!("{}: cannot write the checkpoint {}: {e}", self.name, self.path.display());
            }
        }
    }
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
        assert_eq!(temporary(&p), dir.join(".x.resume.tmp"), "the run's start removes it with the checkpoints");
        assert!(!temporary(&p).exists(), "renamed over the checkpoint");
        std::fs::write(&p, [0xff, 0xff, 0xff]).unwrap();
        assert!(read::<Vec<f64>>(&p).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
