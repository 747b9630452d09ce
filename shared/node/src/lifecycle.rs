//! The phases every process goes through: start-up handshake of its publishers (while it keeps
//! receiving, so its own subscriptions connect too), work, and a short linger after END until
//! its subscribers have what they need.

use core::time::Duration;
use strapnav_bus::{BusError, Exit, Flow, Pub, event_loop};
use strapnav_msgs::Message;

/// Something with subscribers to wait for: a publisher.
pub trait Outlet {
    /// Send one HELLO probe; true once every expected subscriber got it.
    fn probe(&mut self) -> Result<bool, BusError>;
    /// Subscribers still attached.
    fn attached(&self) -> usize;
}

impl<M: Message> Outlet for Pub<M> {
    fn probe(&mut self) -> Result<bool, BusError> {
        Pub::probe(self, i64::MIN)
    }
    fn attached(&self) -> usize {
        self.subscribers()
    }
}

/// Probe every outlet each 10 ms until all are connected, calling `drain` on every wake-up so
/// this process's own subscriptions connect meanwhile. `Ok(false)`: terminated first.
pub fn handshake(
    listeners: &[&strapnav_bus::ListenerRef],
    outlets: &mut [&mut dyn Outlet],
    mut drain: impl FnMut() -> Result<(), BusError>,
) -> Result<bool, BusError> {
    let mut done = vec![false; outlets.len()];
    let exit = event_loop(listeners, Duration::from_millis(10), Some(Duration::from_millis(10)), || {
        drain()?;
        for (k, o) in outlets.iter_mut().enumerate() {
            if !done[k] {
                done[k] = o.probe()?;
            }
        }
        Ok(if done.iter().all(|d| *d) { Flow::Stop } else { Flow::Continue })
    })?;
    Ok(exit == Exit::Done)
}

/// After END: wait (at most `max`) until no subscriber is attached to any outlet.
pub fn linger(outlets: &[&dyn Outlet], max: Duration) -> Result<(), BusError> {
    let start = std::time::Instant::now();
    event_loop(&[], Duration::from_millis(50), Some(Duration::from_millis(20)), || {
        let attached: usize = outlets.iter().map(|o| o.attached()).sum();
        Ok(if attached == 0 || start.elapsed() > max { Flow::Stop } else { Flow::Continue })
    })?;
    Ok(())
}
