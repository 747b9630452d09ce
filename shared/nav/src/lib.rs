//! strapnav's navigation core: the paper's method and a modern error-state filter, as pure
//! computation. Nothing here reads files, talks to other processes or looks at a clock: every
//! input carries its sensor time `t_ns`, and the same inputs give the same outputs bit for bit.
//!
//! The core is split the way the distributed service is: a [`strapdown::Strapdown`] stage
//! (alignment, mechanization, damping loops, magnetometer aiding), an [`ekf::Ekf`] stage (the
//! filter) and a [`supervisor::Supervisor`] (the mode machine), exchanging the messages of
//! [`messages`]. The in-process [`pipeline::Pipeline`] runs them on the same schedule as the
//! processes do, so `solve` and `run` are the same computation; [`merge`] is the event-time
//! merge with watermarks every consuming stage orders its inputs by.
//!
//! Conventions: NED navigation frame, FRD body frame, geodetic latitude/longitude in radians,
//! ellipsoidal height in metres, SI units; attitude as the body-to-NED quaternion `q_bn`.

pub mod alignment;
pub mod attitude;
pub mod config;
pub mod damping;
pub mod ekf;
pub mod liveness;
pub mod mag_aiding;
pub mod mechanization;
pub mod merge;
pub mod messages;
pub mod pipeline;
pub mod runner;
pub mod smoother;
pub mod stale;
pub mod stationary;
pub mod strapdown;
pub mod supervisor;
pub mod time;
pub mod types;

pub use config::{ConfigError, FilterKind, NavConfig};
pub use messages::{EkfOutput, Faults, InsState, Mode, ModeChange};
pub use pipeline::{Pipeline, PipelineStats, Solution};
pub use types::{BaroSample, GpsFix, ImuSample, InputError, MagSample};
