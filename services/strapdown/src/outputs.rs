//! The strapdown's two topics and what goes with publishing on them: the solution before the
//! state (it is what consumers wait for), notifications batched every few epochs, the opt-in
//! latency trace, and live, the idle heartbeat that tells a stalled strapdown from a silent IMU.

use core::time::Duration;
use std::time::Instant;
use strapnav_bus::{BusError, Pub};
use strapnav_msgs::{self as m, Message, flags};
use strapnav_nav::runner::stages::Epoch;
use strapnav_node::convert;
use strapnav_node::trace::Trace;

/// Subscribers are notified every this many epochs within a wake-up (and at its end).
const NOTIFY_EVERY: u64 = 16;

/// Live: an idle strapdown (no IMU sample) says it is alive this often (wall time).
const IDLE_HEARTBEAT: Duration = Duration::from_millis(100);

pub struct Outputs {
    pub ins: Pub<m::InsState>,
    pub sol: Pub<m::NavSolution>,
    trace: Option<Trace>,
    /// epochs published, the last state's time, and when this process last said anything
    epochs: u64,
    last_state_t: Option<i64>,
    last_said: Instant,
    /// something was sent in this wake-up
    sent: bool,
}

impl Outputs {
    pub fn new(ins: Pub<m::InsState>, sol: Pub<m::NavSolution>, trace: Option<Trace>) -> Self {
        Self { ins, sol, trace, epochs: 0, last_state_t: None, last_said: Instant::now(), sent: false }
    }

    /// Replay flow control: an epoch sends one state and at most one solution.
    pub fn have_room(&mut self) -> bool {
        self.ins.has_credit(1) && self.sol.has_credit(1)
    }

    /// Publish one epoch: its solution (when it has one) and its state.
    pub fn epoch(&mut self, e: &Epoch) -> Result<(), BusError> {
        if let Some(sol) = &e.solution {
            self.sol.send_quiet(convert::solution_to_msg(sol, e.state.phase))?;
            if let Some(tr) = &mut self.trace {
                tr.sent(sol.t_ns);
            }
        }
        self.ins.send_quiet(convert::ins_to_msg(&e.state))?;
        self.last_state_t = Some(e.state.t_ns);
        self.sent = true;
        self.epochs += 1;
        if self.epochs.is_multiple_of(NOTIFY_EVERY) {
            self.notify()?;
        }
        Ok(())
    }

    /// Replay: there is no state before `t_ns` + 1 (the gate's announcement).
    pub fn no_state_through(&mut self, t_ns: i64) -> Result<(), BusError> {
        self.ins.send(m::InsState::marker(t_ns, 0, flags::HEARTBEAT)).map(drop)
    }

    /// The end of a wake-up: notify what was sent; live, an idle strapdown heartbeats.
    pub fn end_of_wakeup(&mut self, live: bool) -> Result<(), BusError> {
        if std::mem::take(&mut self.sent) {
            self.last_said = Instant::now();
            self.notify()?;
        } else if live
            && let Some(t) = self.last_state_t
            && self.last_said.elapsed() >= IDLE_HEARTBEAT
        {
            self.ins.send(m::InsState::marker(t, 0, flags::HEARTBEAT))?;
            self.last_said = Instant::now();
        }
        Ok(())
    }

    fn notify(&mut self) -> Result<(), BusError> {
        self.sol.notify()?;
        if let Some(tr) = &mut self.trace {
            tr.notified();
        }
        self.ins.notify()
    }

    /// END on both topics.
    pub fn end(&mut self) -> Result<(), BusError> {
        self.ins.send(m::InsState::marker(i64::MAX, 0, flags::END))?;
        self.sol.send(m::NavSolution::marker(i64::MAX, 0, flags::END)).map(drop)
    }
}
