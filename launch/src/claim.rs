//! What a run claims before it changes anything: its iceoryx2 prefix and its output folder,
//! each by a lock file the launcher holds (`flock`) while the run lives, so the kernel releases
//! it however the launcher ends (even SIGKILL), and a refused run has touched nothing.
//!
//! The prefix's lock is in `/dev/shm` beside the shared memory it protects, whatever the run's
//! root: two runs of one prefix would share file names even with different roots. A prefix
//! that is the beginning of a live run's prefix (or has one as its beginning) is refused too:
//! iceoryx2 names files `<prefix><name>` and a name may begin with anything, so the two
//! domains' files could not be told apart.

use anyhow::{Result, bail};
use std::fs::File;
use std::io::Write;
use std::os::fd::AsRawFd;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// Where prefix locks live, and how they are named: `/dev/shm/.strapnav-<prefix>.lock`.
const SHM: &str = "/dev/shm";
const LOCK_HEAD: &str = ".strapnav-";
const LOCK_TAIL: &str = ".lock";
/// The output folder's lock file.
pub const OUT_LOCK: &str = ".strapnav-run.lock";

fn prefix_lock_path(prefix: &str) -> PathBuf {
    Path::new(SHM).join(format!("{LOCK_HEAD}{prefix}{LOCK_TAIL}"))
}

/// A held lock file: released (and removed) when dropped.
#[derive(Debug)]
pub struct Lock {
    /// held open: the flock lives as long as this descriptor
    _file: File,
    path: PathBuf,
}

impl Drop for Lock {
    fn drop(&mut self) {
        // still ours while the flock is held: remove it, then close (which releases it)
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Try to take the lock at `path` (made if absent). `Ok(Err(holder))`: a live process holds
/// it; `holder` is what it wrote there.
fn try_lock(path: &Path, about: &str) -> std::io::Result<Result<Lock, String>> {
    loop {
        let file = File::options().create(true).truncate(false).read(true).write(true).open(path)?;
        // SAFETY: flock(2) on a descriptor we own; no memory is touched
        let rc = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
        if rc != 0 {
            let e = std::io::Error::last_os_error();
            if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
                return Ok(Err(std::fs::read_to_string(path).unwrap_or_default().trim().to_string()));
            }
            return Err(e);
        }
        // the holder before us may have removed the file between our open and our lock: the
        // lock is ours only if the path still names the file we locked
        let same = std::fs::metadata(path).is_ok_and(|m| file.metadata().is_ok_and(|f| f.ino() == m.ino()));
        if !same {
            continue;
        }
        let mut file = file;
        file.set_len(0)?;
        writeln!(file, "{about}")?;
        return Ok(Ok(Lock { _file: file, path: path.to_path_buf() }));
    }
}

/// A live run's prefix lock, seen from another run.
fn live_prefixes() -> Vec<(String, String)> {
    let mut out = Vec::new();
    let Ok(dir) = std::fs::read_dir(SHM) else { return out };
    for e in dir.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let Some(p) = name.strip_prefix(LOCK_HEAD).and_then(|n| n.strip_suffix(LOCK_TAIL)) else { continue };
        // a lock nobody holds is a dead run's: taking it removes it
        match try_lock(&e.path(), "") {
            Ok(Err(holder)) => out.push((p.to_string(), holder)),
            Ok(Ok(stale)) => drop(stale),
            Err(_) => {}
        }
    }
    out
}

/// What a run holds while it lives: dropping it releases both locks.
#[derive(Debug)]
pub struct Claim {
    _prefix: Lock,
    _out: Lock,
}

/// Claim the prefix and then the output folder (made if absent), or say who holds them and
/// change nothing. `about` is written into the locks (who holds them, for the next refusal).
pub fn claim(prefix: &str, out: &Path, about: &str) -> Result<Claim> {
    let prefix_lock = match try_lock(&prefix_lock_path(prefix), about)? {
        Ok(l) => l,
        Err(holder) => bail!("prefix {prefix:?} is in use by a live run ({holder}): give another run.prefix"),
    };
    for (other, holder) in live_prefixes() {
        if other != prefix && (other.starts_with(prefix) || prefix.starts_with(&other)) {
            bail!(
                "prefix {prefix:?} overlaps the live run's {other:?} ({holder}): one is the beginning of the other, so \
                 their shared-memory files could not be told apart; choose a prefix that is not (e.g. end each with '_')"
            );
        }
    }
    let made = !out.exists();
    std::fs::create_dir_all(out).map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", out.display()))?;
    match try_lock(&out.join(OUT_LOCK), about)? {
        Ok(l) => Ok(Claim { _prefix: prefix_lock, _out: l }),
        Err(holder) => {
            if made {
                let _ = std::fs::remove_dir(out);
            }
            bail!("{}: the output folder of a live run ({holder}): give another --out", out.display())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("strapnav-claim-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn a_held_prefix_or_output_folder_is_refused_and_released_when_dropped() {
        let p = format!("snclaim{}a_", std::process::id());
        let (out1, out2) = (tmp("o1"), tmp("o2"));
        let held = claim(&p, &out1, "launcher pid 1").unwrap();
        let e = claim(&p, &out2, "pid 2").unwrap_err().to_string();
        assert!(e.contains("in use by a live run (launcher pid 1)"), "{e}");
        assert!(!out2.exists(), "a refused run makes nothing");
        let other = format!("snclaim{}b_", std::process::id());
        let e = claim(&other, &out1, "pid 3").unwrap_err().to_string();
        assert!(e.contains("output folder of a live run (launcher pid 1)"), "{e}");
        drop(held);
        assert!(!prefix_lock_path(&p).exists());
        let again = claim(&p, &out1, "pid 4").unwrap();
        drop(again);
        let _ = std::fs::remove_dir_all(&out1);
    }

    #[test]
    fn a_prefix_that_begins_another_live_one_is_refused() {
        let long = format!("snclaim{}cAB_", std::process::id());
        let short = format!("snclaim{}cA", std::process::id());
        let (o1, o2) = (tmp("o3"), tmp("o4"));
        let held = claim(&long, &o1, "pid 5").unwrap();
        let e = claim(&short, &o2, "pid 6").unwrap_err().to_string();
        assert!(e.contains("overlaps the live run's"), "{e}");
        // one that merely shares a beginning is fine
        let fine = claim(&format!("snclaim{}cAC_", std::process::id()), &o2, "pid 7").unwrap();
        drop((held, fine));
        let _ = std::fs::remove_dir_all(&o1);
        let _ = std::fs::remove_dir_all(&o2);
    }
}
