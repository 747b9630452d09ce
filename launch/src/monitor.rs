//! The launcher on the run's bus while it runs: it starts a live run's clock once every driver
//! is connected (`sys/start`), and follows the supervisor's status (`sys/status`) for the
//! progress line on a terminal.

use anyhow::Result;
use core::time::Duration;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::collections::VecDeque;
use std::io::IsTerminal;
use std::time::Instant;
use strapnav_bus::{Bus, BusConfig, Pub, Sub, mono_ns};
use strapnav_msgs::{self as m, Message};

/// The launcher's node name (the run's own: its files are the run's, and `claim_prefix`
/// does not count it as a live run).
pub const NODE: &str = "strapnav-launcher";

/// Between the start message and the first IMU sample's due time: every driver wakes, and
/// sends what precedes the IMU's first sample (GPS, baro, magnetometer at or before it) first.
const START_MARGIN: Duration = Duration::from_millis(100);
/// The start message is repeated this often: for a driver restarted later, and in case a
/// first delivery is lost.
const START_REPEAT: Duration = Duration::from_millis(250);
/// The speed factor shown is measured over this much wall time.
const RATE_WINDOW: Duration = Duration::from_secs(3);

/// A live run's clock, as the launcher will announce it.
pub struct Clock {
    /// Event time of the first IMU sample (ns).
    pub origin_ns: i64,
    pub speed: f64,
    /// Devices: event time is CLOCK_MONOTONIC itself (× the speed, for emulated devices).
    pub monotonic: bool,
}

pub struct Monitor {
    bus: Bus,
    /// live runs: the start topic, the clock to announce, and when it was last sent
    start: Option<(Pub<m::RunStart>, Clock)>,
    sent: Option<(m::RunStart, Instant)>,
    drivers: usize,
    status: Sub<m::RunStatus>,
    last: Option<m::RunStatus>,
    /// (wall, event time s) of recent status messages: the speed factor
    rate: VecDeque<(Instant, f64)>,
    span_s: Option<(f64, f64)>,
    bar: ProgressBar,
    began: Instant,
    fast: bool,
    /// when the supervisor last said anything, whether it has ended, and whether its silence
    /// has been reported
    heard: Option<Instant>,
    status_ended: bool,
    silent: bool,
    /// publishers of the streams ended on a lost driver's behalf (kept until the run ends:
    /// the END lives in the publisher's memory until it is read)
    ended_for: Vec<Box<dyn std::any::Any>>,
}

/// The supervisor says how the run goes every 250 ms: silence this long means it has stalled
/// (its modes come late until it catches up; nobody else decides them).
const SUPERVISOR_SILENT: Duration = Duration::from_secs(1);

impl crate::procs::Watch for Monitor {
    fn tick(&mut self) -> Result<()> {
        Monitor::tick(self)
    }

    fn lost(&mut self, binary: &str) -> Result<bool> {
        match binary {
            "strapnav-gps" => self.end_stream::<m::GpsFix>()?,
            "strapnav-baro" => self.end_stream::<m::BaroSample>()?,
            "strapnav-mag" => self.end_stream::<m::MagSample>()?,
            // nothing navigates without the IMU, and every other process is a stage
            _ => return Ok(false),
        }
        Ok(true)
    }
}

impl Monitor {
    /// Join the run's bus. `clock`: a live run (the start is announced once `drivers`
    /// processes listen for it); `span_s`: the event times of the first and last IMU sample,
    /// when known (the progress bar's length).
    pub fn new(bc: &BusConfig, clock: Option<Clock>, drivers: usize, span_s: Option<(f64, f64)>) -> Result<Self> {
        let bus = Bus::open(bc, NODE)?;
        let fast = clock.is_none();
        let start = match clock {
            Some(c) => Some((bus.publisher::<m::RunStart>(0)?, c)),
            None => None,
        };
        let status = bus.subscriber::<m::RunStatus>()?;
        Ok(Self {
            bus,
            start,
            sent: None,
            drivers,
            status,
            last: None,
            rate: VecDeque::new(),
            span_s,
            bar: progress_bar(span_s),
            began: Instant::now(),
            fast,
            heard: None,
            status_ended: false,
            silent: false,
            ended_for: Vec::new(),
        })
    }

    /// A lost aiding sensor's driver: END on its stream in its place, so every stage stops
    /// waiting for it (a stream declared dead leaves the watermark set) and the run goes on
    /// without the sensor (the supervisor's mode follows: no GPS is an OUTAGE).
    fn end_stream<M: Message + 'static>(&mut self) -> Result<()> {
        let mut p: Pub<M> = self.bus.publisher(0)?;
        p.send(M::marker(i64::MAX, 0, strapnav_msgs::flags::END))?;
        self.ended_for.push(Box::new(p));
        Ok(())
    }

    /// Called every few tens of milliseconds while the run goes: start it when it is ready,
    /// repeat the start, read the status, redraw.
    pub fn tick(&mut self) -> Result<()> {
        if let Some((publisher, clock)) = &mut self.start {
            match &self.sent {
                None if publisher.subscribers() >= self.drivers => {
                    let epoch = mono_ns() + START_MARGIN.as_nanos() as i64;
                    let msg = m::RunStart {
                        // devices: the run's clock is speed × CLOCK_MONOTONIC
                        t_ns: if clock.monotonic {
                            strapnav_node::device::event_ns(epoch, clock.speed)
                        } else {
                            clock.origin_ns
                        },
                        epoch_mono_ns: epoch,
                        speed: clock.speed,
                        ..Default::default()
                    };
                    publisher.send(msg)?;
                    tracing::debug!(
                        "every driver is connected ({:.2} s after the start): the run's clock starts",
                        self.began.elapsed().as_secs_f64()
                    );
                    self.sent = Some((msg, Instant::now()));
                }
                Some((msg, at)) if at.elapsed() >= START_REPEAT => {
                    publisher.send(*msg)?;
                    self.sent = Some((*msg, Instant::now()));
                }
                _ => {}
            }
        }
        let mut latest = None;
        let mut ended = false;
        let n = self.status.drain(|s| {
            ended |= s.is_end();
            if !s.is_marker() && !s.is_end() {
                latest = Some(s);
            }
        })?;
        self.status_ended |= ended;
        if n > 0 {
            if self.silent {
                self.bar.suspend(|| tracing::warn!("the supervisor is back: the modes are decided again"));
                self.silent = false;
            }
            self.heard = Some(Instant::now());
        } else if !self.status_ended
            && !self.silent
            && let Some(at) = self.heard
            && at.elapsed() >= SUPERVISOR_SILENT
        {
            self.bar.suspend(|| {
                tracing::warn!(
                    "the supervisor has said nothing for {:.1} s: stalled? (modes come late until it catches up)",
                    at.elapsed().as_secs_f64()
                )
            });
            self.silent = true;
        }
        if let Some(s) = latest {
            let now = Instant::now();
            self.rate.push_back((now, s.t_ns as f64 / 1e9));
            while self.rate.front().is_some_and(|(at, _)| now.duration_since(*at) > RATE_WINDOW) {
                self.rate.pop_front();
            }
            self.last = Some(s);
            self.redraw();
        }
        Ok(())
    }

    /// Event time per wall time over the last few seconds.
    fn speed_factor(&self) -> Option<f64> {
        let ((a, ta), (b, tb)) = (self.rate.front()?, self.rate.back()?);
        let wall = b.duration_since(*a).as_secs_f64();
        (wall > 0.2).then(|| (tb - ta) / wall)
    }

    fn redraw(&self) {
        let Some(s) = self.last else { return };
        let t = s.t_ns as f64 / 1e9;
        if let Some((first, _)) = self.span_s {
            self.bar.set_position(((t - first).max(0.0) * 10.0) as u64);
        }
        self.bar.set_message(describe(&s, self.span_s, self.speed_factor(), self.fast));
    }

    /// Clear the bar and leave the bus.
    pub fn finish(self) {
        self.bar.finish_and_clear();
        drop(self.bus);
    }
}

/// `t 123.4 / 900.0 s · NAV · GPS valid · ×1.00`
fn describe(s: &m::RunStatus, span_s: Option<(f64, f64)>, speed: Option<f64>, fast: bool) -> String {
    let t = s.t_ns as f64 / 1e9;
    let mode = m::mode::NAMES.get(s.mode as usize).copied().unwrap_or("?");
    let gps = match s.gps {
        m::gps_state::NONE => "no GPS stream".to_string(),
        m::gps_state::WAITING => "GPS: waiting for a fix".to_string(),
        m::gps_state::VALID => "GPS valid".to_string(),
        m::gps_state::LOST if s.last_fix_ns > i64::MIN => {
            format!("GPS lost {:.1} s", (s.t_ns - s.last_fix_ns) as f64 / 1e9)
        }
        m::gps_state::LOST => "GPS lost".to_string(),
        m::gps_state::REJECTED => "GPS rejected".to_string(),
        _ => "GPS ?".to_string(),
    };
    let time = match span_s {
        Some((_, last)) => format!("t {t:.1} / {last:.1} s"),
        None => format!("t {t:.1} s"),
    };
    let pace = match speed {
        Some(x) if fast => format!("fast ×{x:.0}"),
        Some(x) => format!("×{x:.2}"),
        None => (if fast { "fast" } else { "live" }).to_string(),
    };
    format!("{time} · {mode} · {gps} · {pace}")
}

/// A bar over the run's event time (tenths of a second), drawn only on a terminal.
fn progress_bar(span_s: Option<(f64, f64)>) -> ProgressBar {
    let len = span_s.map(|(a, b)| ((b - a).max(0.0) * 10.0) as u64);
    let bar = match len {
        Some(n) => ProgressBar::new(n),
        None => ProgressBar::no_length(),
    };
    if std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::stderr_with_hz(4));
        // one line whatever the terminal's width: the message is cut, not wrapped
        let template =
            if len.is_some() { "{elapsed:>4} [{bar:20}] {wide_msg}" } else { "{elapsed:>4} {spinner} {wide_msg}" };
        if let Ok(style) = ProgressStyle::with_template(template) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_message("starting the run's processes");
        bar.enable_steady_tick(Duration::from_millis(250));
    } else {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_status_line_says_time_mode_gps_and_pace() {
        let s = m::RunStatus {
            t_ns: 123_400_000_000,
            mode: m::mode::OUTAGE,
            gps: m::gps_state::LOST,
            last_fix_ns: 120_000_000_000,
            ..Default::default()
        };
        assert_eq!(
            describe(&s, Some((0.01, 900.0)), Some(1.0), false),
            "t 123.4 / 900.0 s · OUTAGE · GPS lost 3.4 s · ×1.00"
        );
        let s = m::RunStatus { mode: m::mode::NAV, gps: m::gps_state::VALID, ..s };
        assert_eq!(describe(&s, None, Some(45.2), true), "t 123.4 s · NAV · GPS valid · fast ×45");
    }
}
