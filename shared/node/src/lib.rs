//! The runtime of a strapnav process: the run file every process reads ([`run`]), the wire ↔
//! core conversions ([`convert`]), the event-time merge with watermarks ([`merge`], the core's), driver
//! sources ([`source`]), the inbox feeding subscribers into a process's [`Runner`] ([`inbox`]), the recorder's
//! log ([`log`]) and the opt-in latency trace ([`trace`]).

pub mod checkpoint;
pub mod convert;
pub mod device;
mod device_driver;
pub mod driver;
pub mod inbox;
pub mod lifecycle;
pub mod log;
/// The event-time merge lives in the core (it is pure); here for the services that use it.
pub use strapnav_nav::merge;
pub mod run;
pub mod source;
pub mod trace;

pub use merge::{LiveOrder, Merger};
pub use run::{RunSpec, Sensor, SourceSpec};
pub use strapnav_nav::runner::{Order, Runner, Step, Wait};
