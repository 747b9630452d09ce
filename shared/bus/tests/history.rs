//! Topics with history: a subscriber that joins late gets the last message at once, as a
//! late joiner of `nav/mode` learns the current mode.

use core::time::Duration;
use strapnav_bus::{Bus, BusConfig, Flow, event_loop, remove_run_files};
use strapnav_msgs::{ModeChange, mode};

#[test]
fn a_late_subscriber_gets_the_last_mode_at_once() {
    let prefix = format!("snh{}_", std::process::id());
    let bc = BusConfig::new(prefix.clone(), std::env::temp_dir().join("strapnav-test").join(&prefix), false);
    let publisher_bus = Bus::open(&bc, "supervisor").unwrap();
    let mut p = publisher_bus.publisher::<ModeChange>(0).unwrap();
    p.send(ModeChange { t_ns: 5, mode: mode::ALIGN, ..Default::default() }).unwrap();
    p.send(ModeChange { t_ns: 7, mode: mode::NAV, ..Default::default() }).unwrap();
    // long after, another process subscribes
    let late = Bus::open(&bc, "late").unwrap();
    // as an outside watcher does: opening the topic as it is (`strapnav echo`)
    let observed = late.observe::<ModeChange>().unwrap().expect("the topic exists");
    let sub = &observed.sub;
    // the publisher, waking for its own reasons, serves the newcomer
    p.serve_late_joiners().unwrap();
    let mut got = Vec::new();
    let mut rounds = 0;
    event_loop(&[sub.listener()], Duration::from_millis(20), None, || {
        sub.drain(|m| got.push((m.t_ns, m.mode))).unwrap();
        rounds += 1;
        Ok(if !got.is_empty() || rounds > 50 { Flow::Stop } else { Flow::Continue })
    })
    .unwrap();
    assert_eq!(got, vec![(7, mode::NAV)], "the last mode only, at once");
    assert!(rounds <= 2, "{rounds} wake-ups");
    drop((observed, late, p, publisher_bus));
    remove_run_files(&bc, strapnav_bus::RootOwner::Run).unwrap();
}
