//! Lossless delivery: a publisher flooding a slower subscriber in a lossless bus loses nothing.

use core::time::Duration;
use strapnav_bus::{Bus, BusConfig, Flow, event_loop, remove_run_files};
use strapnav_msgs::{ImuSample, Message, flags};

#[test]
fn a_flood_into_a_slow_subscriber_loses_nothing_when_lossless() {
    let prefix = format!("snt{}_", std::process::id());
    let bc = BusConfig {
        prefix: prefix.clone(),
        root: std::env::temp_dir().join("strapnav-test").join(&prefix),
        lossless: true,
    };
    let n = 20_000i64;
    let sender = {
        let bc = bc.clone();
        std::thread::spawn(move || {
            let bus = Bus::open(&bc, "flood").unwrap();
            let mut p = bus.publisher::<ImuSample>(1).unwrap();
            assert!(p.handshake(Duration::from_millis(5)).unwrap());
            let mut recipients = Vec::new();
            for k in 1..=n {
                assert!(p.wait_for_credit().unwrap());
                recipients.push(p.send_quiet(ImuSample { t_ns: k, ..Default::default() }).unwrap());
                if k % 16 == 0 {
                    p.notify().unwrap();
                }
            }
            p.send(ImuSample::marker(n, 0, flags::END)).unwrap();
            let zero = recipients.iter().filter(|r| **r == 0).count();
            while p.subscribers() > 0 {
                std::thread::sleep(Duration::from_millis(10));
            }
            zero
        })
    };
    let bus = Bus::open(&bc, "slow").unwrap();
    let sub = bus.subscriber::<ImuSample>().unwrap();
    let mut got = Vec::new();
    let mut ended = false;
    let start = std::time::Instant::now();
    event_loop(&[sub.listener()], Duration::from_millis(20), None, || {
        sub.drain(|m| if m.is_end() { ended = true } else { got.push(m.t_ns) }).unwrap();
        // a slow consumer
        std::thread::sleep(Duration::from_millis(20));
        Ok(if ended || start.elapsed() > Duration::from_secs(20) { Flow::Stop } else { Flow::Continue })
    })
    .unwrap();
    drop(sub);
    let zero = sender.join().unwrap();
    drop(bus);
    remove_run_files(&bc).unwrap();
    assert!(ended);
    assert_eq!(
        got.len() as i64,
        n,
        "sends reaching nobody: {zero}; first gap: {:?}",
        got.windows(2).find(|w| w[1] != w[0] + 1)
    );
}

#[test]
fn a_subscriber_that_stalls_for_a_second_still_gets_everything() {
    let prefix = format!("snu{}_", std::process::id());
    let bc = BusConfig {
        prefix: prefix.clone(),
        root: std::env::temp_dir().join("strapnav-test").join(&prefix),
        lossless: true,
    };
    let n = 50_000i64;
    let consumer = |stall: bool| {
        let bc = bc.clone();
        std::thread::spawn(move || {
            let bus = Bus::open(&bc, if stall { "stall" } else { "fast" }).unwrap();
            let sub = bus.subscriber::<ImuSample>().unwrap();
            let mut got = Vec::new();
            let mut ended = false;
            let mut wakes = 0;
            event_loop(&[sub.listener()], Duration::from_millis(20), None, || {
                wakes += 1;
                if stall && wakes == 20 {
                    std::thread::sleep(Duration::from_secs(1));
                }
                sub.drain(|m| if m.is_end() { ended = true } else { got.push(m.t_ns) }).unwrap();
                Ok(if ended { Flow::Stop } else { Flow::Continue })
            })
            .unwrap();
            got
        })
    };
    let two = std::env::var("ONE").is_err();
    let a = two.then(|| consumer(false));
    let b = consumer(true);
    let bus = Bus::open(&bc, "flood").unwrap();
    let mut p = bus.publisher::<ImuSample>(if two { 2 } else { 1 }).unwrap();
    assert!(p.handshake(Duration::from_millis(5)).unwrap());
    for k in 1..=n {
        assert!(p.wait_for_credit().unwrap());
        p.send_quiet(ImuSample { t_ns: k, ..Default::default() }).unwrap();
        if k % 16 == 0 {
            p.notify().unwrap();
        }
    }
    p.send(ImuSample::marker(n, 0, flags::END)).unwrap();
    let (ga, gb) = (a.map(|a| a.join().unwrap()).unwrap_or_else(|| (1..=n).collect()), b.join().unwrap());
    drop(p);
    drop(bus);
    remove_run_files(&bc).unwrap();
    for (name, got) in [("fast", ga), ("stalling", gb)] {
        assert_eq!(
            got.len() as i64,
            n,
            "{name}: first gap {:?}, first {:?}, last {:?}",
            got.windows(2).find(|w| w[1] != w[0] + 1),
            got.first(),
            got.last()
        );
    }
}
