//! Which processes of the run died: iceoryx2's list of the run's nodes, compared once a second
//! with the last one. A process died when iceoryx2 sees it dead, or when it vanished and its
//! name came back under another pid (the restarted process's start-up cleaned up after it);
//! one that vanished otherwise exited cleanly.

use std::collections::BTreeMap;
use strapnav_bus::NodeInfo;

/// What became of a process that was alive at the last look.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Fate {
    Exited { name: String, pid: i32 },
    Died { name: String, pid: i32, restarted_as: Option<i32> },
}

impl Fate {
    /// Log it as process `me`; a death is also for `sys/health`: its (name, pid).
    pub fn report(&self, me: &str) -> Option<(&str, i32)> {
        match self {
            Fate::Exited { name, pid } => {
                let name = if name.is_empty() { "without a node name" } else { name.as_str() };
                tracing::info!("{me}: process {name} (pid {pid}) exited");
                None
            }
            Fate::Died { name, pid, restarted_as: Some(new) } => {
                tracing::warn!(
                    "{me}: process {name} (pid {pid}) died; restarted as pid {new}; its resources were cleaned up"
                );
                Some((name, *pid))
            }
            Fate::Died { name, pid, restarted_as: None } => {
                tracing::warn!("{me}: process {name} (pid {pid}) died; its resources were cleaned up");
                Some((name, *pid))
            }
        }
    }
}

/// The processes alive at the last look.
#[derive(Debug, Default)]
pub struct Deaths {
    alive: BTreeMap<i32, String>,
}

impl Deaths {
    /// Compare the run's nodes now with the last look.
    pub fn look(&mut self, nodes: Vec<NodeInfo>) -> Vec<Fate> {
        let vanished: Vec<(i32, String)> = self
            .alive
            .iter()
            .filter(|(pid, _)| !nodes.iter().any(|n| n.alive && n.pid == **pid))
            .map(|(pid, name)| (*pid, name.clone()))
            .collect();
        let mut fates = Vec::new();
        for (pid, name) in vanished {
            self.alive.remove(&pid);
            let dead = nodes.iter().any(|n| !n.alive && n.pid == pid);
            let successor = nodes.iter().find(|n| n.alive && n.name == name && n.pid != pid).map(|n| n.pid);
            fates.push(if dead || successor.is_some() {
                Fate::Died { name, pid, restarted_as: successor }
            } else {
                Fate::Exited { name, pid }
            });
        }
        for n in nodes.into_iter().filter(|n| n.alive) {
            self.alive.entry(n.pid).or_insert(n.name);
        }
        fates
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node(name: &str, pid: i32, alive: bool) -> NodeInfo {
        NodeInfo { name: name.into(), pid, alive }
    }

    #[test]
    fn a_dead_a_restarted_and_an_exited_process_are_told_apart() {
        let mut d = Deaths::default();
        assert!(d.look(vec![node("gps", 1, true), node("mag", 2, true), node("baro", 3, true)]).is_empty());
        // gps seen dead, mag's name back under pid 7, baro gone without being seen dead
        let fates = d.look(vec![node("gps", 1, false), node("mag", 7, true)]);
        assert_eq!(
            fates,
            vec![
                Fate::Died { name: "gps".into(), pid: 1, restarted_as: None },
                Fate::Died { name: "mag".into(), pid: 2, restarted_as: Some(7) },
                Fate::Exited { name: "baro".into(), pid: 3 },
            ]
        );
        assert!(d.look(vec![node("mag", 7, true)]).is_empty(), "told once");
    }
}
