//! Lossless delivery: a publisher flooding a slower subscriber in a lossless bus loses nothing.

use core::time::Duration;
use strapnav_bus::{Bus, BusConfig, Flow, event_loop, remove_run_files};
use strapnav_msgs::{ImuSample, Message, flags};

/// A lossless bus of its own for one test (`tag` keeps the tests' prefixes apart).
fn lossless_bus(tag: &str) -> BusConfig {
    let prefix = format!("{tag}{}_", std::process::id());
    BusConfig::new(prefix.clone(), std::env::temp_dir().join("strapnav-test").join(&prefix), true)
}

#[test]
fn a_flood_into_a_slow_subscriber_loses_nothing_when_lossless() {
    let bc = lossless_bus("snt");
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
    remove_run_files(&bc, strapnav_bus::RootOwner::Run).unwrap();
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
    let bc = lossless_bus("snu");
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
    remove_run_files(&bc, strapnav_bus::RootOwner::Run).unwrap();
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

#[test]
fn a_lost_acknowledgement_does_not_leave_its_publisher_waiting() {
    use strapnav_bus::WINDOW;
    use strapnav_msgs::BaroSample;
    let bc = lossless_bus("snv");
    // the run's files go however the test ends (declared first: dropped after the nodes)
    struct Cleanup(BusConfig);
    impl Drop for Cleanup {
        fn drop(&mut self) {
            let _ = remove_run_files(&self.0, strapnav_bus::RootOwner::Run);
        }
    }
    let _cleanup = Cleanup(bc.clone());
    let (a, b, c) = (Bus::open(&bc, "imu").unwrap(), Bus::open(&bc, "ins").unwrap(), Bus::open(&bc, "other").unwrap());
    let mut p = a.publisher::<ImuSample>(1).unwrap();
    let s = b.subscriber::<ImuSample>().unwrap();
    let mut noise_p = c.publisher::<BaroSample>(1).unwrap();
    // the same node subscribes another topic: its acknowledgements share one queue towards
    // each publisher (iceoryx2 keeps one per publisher-subscriber connection)
    let noise_s = b.subscriber::<BaroSample>().unwrap();
    // handshakes, one thread playing both sides
    let mut connected = false;
    for k in 0..1000 {
        connected = p.probe(k).unwrap() & noise_p.probe(k).unwrap();
        if connected {
            break;
        }
        s.drain(|_| {}).unwrap();
        noise_s.drain(|_| {}).unwrap();
    }
    assert!(connected);
    // the publisher uses up its credit; the subscriber takes everything and says so once
    let mut sent = 0;
    while p.has_credit(1) && sent < 10 * WINDOW {
        p.send_quiet(ImuSample { t_ns: sent as i64, ..Default::default() }).unwrap();
        sent += 1;
    }
    let mut got = 0u64;
    s.drain(|_| got += 1).unwrap();
    assert_eq!(got, sent);
    // before the publisher reads it, the node's acknowledgements of its other topic push it
    // out of the publisher's acknowledgement queue (which keeps the newest)
    for k in 0..3000 {
        noise_p.send_quiet(BaroSample { t_ns: k, ..Default::default() }).unwrap();
        noise_s.drain(|_| {}).unwrap();
    }
    assert!(!p.has_credit(1), "the acknowledgement was not lost: the test shows nothing");
    // the idle subscriber says it again within its repeat period (time-based: let it pass)
    let start = std::time::Instant::now();
    let mut credit = false;
    while !credit && start.elapsed() < Duration::from_secs(2) {
        std::thread::sleep(Duration::from_millis(10));
        s.drain(|_| {}).unwrap();
        credit = p.has_credit(1);
    }
    assert!(credit, "the publisher still waits for credit after {:?}", start.elapsed());
}
