//! A run's files in shared memory and its iceoryx2 root folder, and what may be removed of
//! them. Clean-up never matches by a wildcard: iceoryx2 names its files `<prefix><name>`, and
//! a name may begin with anything (a base64url hash), so another domain's files can start
//! with this prefix (`relpA` is a prefix of `relpAB_…`). A node's own resources go through
//! iceoryx2's stale-resource clean-up of dead nodes ([`Bus::sweep_dead_nodes`]); what is left
//! once every node is gone is one file per domain in `/dev/shm` (its global management
//! segment) and the root's empty folders.

use super::*;

/// Who made the root folder: only one the run made is removed (with what its dead nodes left
/// in its iceoryx2 folders); a given one keeps everything not known to be the run's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RootOwner {
    /// The run made it (it did not exist): removed at the end when empty.
    Run,
    /// It existed before (a user's folder, shared by several domains): left in place.
    Given,
}

/// The version part of iceoryx2's global management segment's name.
const ICEORYX2_VERSION: &str = "0_10_0";

/// Whether `name` is the global management segment of `prefix`: iceoryx2 names it
/// `<prefix><40 hex digits of a type hash>_node.<version>.global_mgmt`, so another prefix that
/// begins with this one cannot match (its remainder would not be exactly the hash).
fn is_global_mgmt(name: &str, prefix: &str) -> bool {
    let Some(rest) = name.strip_prefix(prefix) else { return false };
    let Some(hash) = rest.strip_suffix(&format!("_node.{ICEORYX2_VERSION}.global_mgmt")) else { return false };
    hash.len() == 40 && hash.bytes().all(|b| b.is_ascii_hexdigit())
}

/// iceoryx2's global management segment of the domain, if present: one small file in
/// `/dev/shm`, made by the first node of the prefix.
pub fn global_mgmt_file(bc: &BusConfig) -> Option<PathBuf> {
    std::fs::read_dir("/dev/shm")
        .ok()?
        .flatten()
        .find(|e| is_global_mgmt(&e.file_name().to_string_lossy(), &bc.prefix))
        .map(|e| e.path())
}

/// The folders iceoryx2 makes in a root (its `nodes` and `services` directories).
fn root_folders(bc: &BusConfig) -> [PathBuf; 2] {
    [bc.root.join("nodes"), bc.root.join("services")]
}

/// What [`remove_run_files`] did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Cleanup {
    /// Files and folders removed.
    pub removed: Vec<PathBuf>,
    /// Files of the prefix left in place: not known to be this domain's (another domain's name
    /// may begin with this prefix) or not empty.
    pub left: Vec<PathBuf>,
}

fn remove_if(
    path: &StdPath,
    removed: &mut Vec<PathBuf>,
    f: fn(&StdPath) -> std::io::Result<()>,
) -> std::io::Result<()> {
    match f(path) {
        Ok(()) => {
            removed.push(path.to_path_buf());
            Ok(())
        }
        // absent, or not empty (another domain's, or a user's, files are in it): left alone
        Err(e) if matches!(e.kind(), std::io::ErrorKind::NotFound | std::io::ErrorKind::DirectoryNotEmpty) => Ok(()),
        Err(e) => Err(e),
    }
}

/// Remove what a finished domain leaves: its global management segment, the root's iceoryx2
/// folders (empty ones only in a given root; with their contents in a root the run made, which
/// holds nothing else), and the root itself if the run made it and it is then empty. Call only once no
/// node of the domain is alive (after [`Bus::sweep_dead_nodes`] has removed the dead ones'
/// resources). Nothing is removed by a wildcard; other files that begin with the prefix are
/// returned in [`Cleanup::left`].
pub fn remove_run_files(bc: &BusConfig, owner: RootOwner) -> std::io::Result<Cleanup> {
    let mut c = Cleanup::default();
    if let Some(f) = global_mgmt_file(bc) {
        remove_if(&f, &mut c.removed, |p| std::fs::remove_file(p))?;
    }
    for d in root_folders(bc) {
        // a root the run made holds nothing but the run's own iceoryx2 files, all of dead nodes
        // by now: what a dead node's clean-up left half done (two processes sweeping the same
        // dead node at once, a driver killed again and again) goes with it
        let f: fn(&StdPath) -> std::io::Result<()> =
            if owner == RootOwner::Run { |p| std::fs::remove_dir_all(p) } else { |p| std::fs::remove_dir(p) };
        remove_if(&d, &mut c.removed, f)?;
    }
    if owner == RootOwner::Run {
        remove_if(&bc.root, &mut c.removed, |p| std::fs::remove_dir(p))?;
    }
    c.left = shm_files(bc);
    for d in root_folders(bc) {
        if d.exists() {
            c.left.push(d);
        }
    }
    Ok(c)
}

/// `/dev/shm` files whose names begin with the prefix (possibly another domain's as well).
fn shm_files(bc: &BusConfig) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Ok(dir) = std::fs::read_dir("/dev/shm") {
        for e in dir.flatten() {
            if e.file_name().to_string_lossy().starts_with(&bc.prefix) {
                out.push(e.path());
            }
        }
    }
    out.sort();
    out
}

/// The run's leftover files (for tests and the launcher's start-up): `/dev/shm/<prefix>*` and
/// the root's iceoryx2 folders if present.
pub fn run_files(bc: &BusConfig) -> Vec<PathBuf> {
    let mut out = shm_files(bc);
    out.extend(root_folders(bc).into_iter().filter(|d| d.exists()));
    out
}

/// Make the domain's global management segment readable and writable by its owner and group
/// only (iceoryx2 makes it world-writable). Called after the first node of a run.
pub fn restrict_global_mgmt(bc: &BusConfig) -> std::io::Result<()> {
    use std::os::unix::fs::PermissionsExt;
    match global_mgmt_file(bc) {
        Some(f) => std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o660)),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_root_the_run_made_is_removed_with_what_dead_nodes_left_and_a_given_one_is_kept() {
        let base = std::env::temp_dir().join(format!("strapnav-files-{}", std::process::id()));
        for owner in [RootOwner::Run, RootOwner::Given] {
            let root = base.join(format!("{owner:?}"));
            let half_cleaned = root.join("nodes").join("1109194326318599389866992082450");
            std::fs::create_dir_all(&half_cleaned).unwrap();
            std::fs::write(half_cleaned.join("x_node.details"), "").unwrap();
            std::fs::write(root.join("nodes").join("x.node_monitor"), "").unwrap();
            let bc = BusConfig::new("snt_files_x_", root.clone(), false);
            let c = remove_run_files(&bc, owner).unwrap();
            match owner {
                RootOwner::Run => assert!(!root.exists() && c.left.is_empty(), "{c:?}"),
                RootOwner::Given => assert!(half_cleaned.exists() && !c.left.is_empty(), "{c:?}"),
            }
        }
        let _ = std::fs::remove_dir_all(&base);
    }

    #[test]
    fn the_management_segment_is_matched_by_its_exact_name_only() {
        let hash = "9204dd183d1c4d8e1ff592a30766ffa6765aa8b5";
        let name = format!("relpA{hash}_node.0_10_0.global_mgmt");
        assert!(is_global_mgmt(&name, "relpA"));
        // another domain whose prefix begins with this one
        assert!(!is_global_mgmt(&format!("relpAB_{hash}_node.0_10_0.global_mgmt"), "relpA"));
        assert!(!is_global_mgmt(&format!("relpA{hash}_node.0_9_0.global_mgmt"), "relpA"));
        assert!(!is_global_mgmt("relpA_other_file", "relpA"));
    }
}
