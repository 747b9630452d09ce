//! The Earth as strapnav sees it: the WGS-84 ellipsoid, its normal gravity and rotation,
//! geodetic conversions, the standard atmosphere (barometric height) and the World Magnetic
//! Model.
//!
//! Conventions (one inside the whole project): navigation frame NED, geodetic latitude φ and
//! longitude λ in radians, ellipsoidal height h in metres, velocities in m/s, rates in rad/s.
//! Degrees appear only at the edges (files, logs, plots), never here.

pub mod atmosphere;
pub mod geodesy;
pub mod gravity;
pub mod magnetic;
pub mod wgs84;

pub use geodesy::{Geodetic, ned_offset, offset_geodetic};
pub use gravity::normal_gravity;
pub use wgs84::{OMEGA_IE, earth_rate_ned, position_rate, radii, transport_rate_ned};
