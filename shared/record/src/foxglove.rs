//! The solution as Foxglove's well-known messages, so a recording opens in Foxglove with a map
//! (`foxglove.LocationFix`) and a 3-D pose (`foxglove.PoseInFrame`), in JSON as Foxglove
//! documents them (https://docs.foxglove.dev/docs/visualization/message-schemas).
//!
//! Frames at this edge are Foxglove's (ROS's): positions and velocities East-North-Up, the body
//! Forward-Left-Up. Inside strapnav everything is NED / FRD; the conversions are here only.

use serde_json::{Value, json};
use strapnav_earth::geodesy::{Geodetic, ned_offset};
use strapnav_msgs::NavSolution;

/// Channel of the solution as a `foxglove.LocationFix`.
pub const LOCATION_TOPIC: &str = "/strapnav/location";
/// Channel of the solution as a `foxglove.PoseInFrame` (local ENU about the first position).
pub const POSE_TOPIC: &str = "/strapnav/pose";
pub const LOCATION_SCHEMA_NAME: &str = "foxglove.LocationFix";
pub const POSE_SCHEMA_NAME: &str = "foxglove.PoseInFrame";
/// The body's frame in the LocationFix, and the pose's parent frame.
pub const BODY_FRAME: &str = "strapnav_body";
pub const LOCAL_FRAME: &str = "strapnav_local_enu";

/// `{sec, nsec}` of an event time (ns; before 0: 0).
fn timestamp(t_ns: i64) -> Value {
    let t = t_ns.max(0) as u64;
    json!({ "sec": t / 1_000_000_000, "nsec": t % 1_000_000_000 })
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// The solution as a LocationFix; none while it has no position (start-up).
pub fn location_fix(s: &NavSolution) -> Option<Value> {
    if !finite(&[s.lat_rad, s.lon_rad, s.h_m]) {
        return None;
    }
    let [sn, se, sd] = s.std_pos_ned_m;
    // ENU, row-major, per axis: DIAGONAL_KNOWN (2); UNKNOWN (0) without σ
    let (cov, kind) = if finite(&s.std_pos_ned_m) {
        ([se * se, 0.0, 0.0, 0.0, sn * sn, 0.0, 0.0, 0.0, sd * sd], 2)
    } else {
        ([0.0; 9], 0)
    };
    let mut fix = json!({
        "timestamp": timestamp(s.t_ns),
        "frame_id": BODY_FRAME,
        "latitude": s.lat_rad.to_degrees(),
        "longitude": s.lon_rad.to_degrees(),
        "altitude": s.h_m,
        "position_covariance": cov,
        "position_covariance_type": kind,
    });
    // optional fields of newer Foxglove versions, when known
    if s.yaw_rad.is_finite() {
        fix["heading"] = json!(s.yaw_rad.rem_euclid(std::f64::consts::TAU));
    }
    if finite(&s.vel_ned_m_s) {
        let [vn, ve, vd] = s.vel_ned_m_s;
        fix["velocity"] = json!({ "x": ve, "y": vn, "z": -vd });
    }
    Some(fix)
}

/// Body FLU → local ENU as a quaternion `[x, y, z, w]`, from the NED/FRD Euler angles (rad):
/// ENU yaw = π/2 − heading, FLU pitch = −pitch, roll unchanged, composed Z·Y·X.
pub fn flu_to_enu_quaternion(roll_rad: f64, pitch_rad: f64, yaw_rad: f64) -> [f64; 4] {
    let (r, p, y) = (roll_rad / 2.0, -pitch_rad / 2.0, (std::f64::consts::FRAC_PI_2 - yaw_rad) / 2.0);
    let (sr, cr, sp, cp, sy, cy) = (r.sin(), r.cos(), p.sin(), p.cos(), y.sin(), y.cos());
    [sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy]
}

/// Poses in a local ENU frame about the first position written.
#[derive(Default)]
pub struct Poses {
    origin: Option<Geodetic>,
}

impl Poses {
    /// The solution as a PoseInFrame; none without a position or an attitude.
    pub fn pose(&mut self, s: &NavSolution) -> Option<Value> {
        if !finite(&[s.lat_rad, s.lon_rad, s.h_m, s.roll_rad, s.pitch_rad, s.yaw_rad]) {
            return None;
        }
        let here = Geodetic { lat_rad: s.lat_rad, lon_rad: s.lon_rad, h_m: s.h_m };
        let origin = *self.origin.get_or_insert(here);
        let ned = ned_offset(&origin, &here);
        let [x, y, z, w] = flu_to_enu_quaternion(s.roll_rad, s.pitch_rad, s.yaw_rad);
        Some(json!({
            "timestamp": timestamp(s.t_ns),
            "frame_id": LOCAL_FRAME,
            "pose": {
                "position": { "x": ned.y, "y": ned.x, "z": -ned.z },
                "orientation": { "x": x, "y": y, "z": z, "w": w },
            },
        }))
    }
}

/// JSON Schema of the LocationFix messages written here: Foxglove's documented fields.
pub fn location_schema() -> Value {
    let time = time_schema();
    let vector = vector3_schema();
    json!({
        "title": LOCATION_SCHEMA_NAME,
        "description": "A navigation satellite fix for any Global Navigation Satellite System",
        "type": "object",
        "properties": {
            "timestamp": time,
            "frame_id": { "type": "string" },
            "latitude": { "type": "number", "description": "Latitude in degrees" },
            "longitude": { "type": "number", "description": "Longitude in degrees" },
            "altitude": { "type": "number", "description": "Altitude in meters" },
            "position_covariance": {
                "type": "array", "items": { "type": "number" }, "minItems": 9, "maxItems": 9,
                "description": "Position covariance (m^2), East-North-Up, row-major"
            },
            "position_covariance_type": {
                "title": "foxglove.PositionCovarianceType",
                "oneOf": [
                    { "title": "UNKNOWN", "const": 0 },
                    { "title": "APPROXIMATED", "const": 1 },
                    { "title": "DIAGONAL_KNOWN", "const": 2 },
                    { "title": "KNOWN", "const": 3 }
                ]
            },
            "heading": { "type": "number", "description": "Heading (yaw angle), in radians, clockwise from north" },
            "velocity": vector
        },
        "required": ["timestamp", "frame_id", "latitude", "longitude", "altitude", "position_covariance", "position_covariance_type"]
    })
}

/// JSON Schema of the PoseInFrame messages written here.
pub fn pose_schema() -> Value {
    let point = vector3_schema();
    json!({
        "title": POSE_SCHEMA_NAME,
        "description": "A timestamped pose for an object or reference frame in 3D space",
        "type": "object",
        "properties": {
            "timestamp": time_schema(),
            "frame_id": { "type": "string" },
            "pose": {
                "title": "foxglove.Pose",
                "type": "object",
                "properties": {
                    "position": point,
                    "orientation": {
                        "title": "foxglove.Quaternion",
                        "type": "object",
                        "properties": {
                            "x": { "type": "number" }, "y": { "type": "number" },
                            "z": { "type": "number" }, "w": { "type": "number" }
                        },
                        "required": ["x", "y", "z", "w"]
                    }
                },
                "required": ["position", "orientation"]
            }
        },
        "required": ["timestamp", "frame_id", "pose"]
    })
}

fn time_schema() -> Value {
    json!({
        "type": "object",
        "title": "time",
        "properties": {
            "sec": { "type": "integer", "minimum": 0 },
            "nsec": { "type": "integer", "minimum": 0, "maximum": 999_999_999 }
        }
    })
}

fn vector3_schema() -> Value {
    json!({
        "title": "foxglove.Vector3",
        "type": "object",
        "properties": { "x": { "type": "number" }, "y": { "type": "number" }, "z": { "type": "number" } },
        "required": ["x", "y", "z"]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rotate `v` by the unit quaternion `[x, y, z, w]`.
    fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
        let [x, y, z, w] = q;
        let u = [x, y, z];
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
        };
        let t = cross(u, v).map(|c| 2.0 * c);
        let c = cross(u, t);
        [v[0] + w * t[0] + c[0], v[1] + w * t[1] + c[1], v[2] + w * t[2] + c[2]]
    }

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn the_body_axes_point_where_the_ned_angles_say_in_enu() {
        let d = f64::to_radians;
        // heading east: the nose (FLU x) points east (ENU x), the left wing north
        let q = flu_to_enu_quaternion(0.0, 0.0, d(90.0));
        assert!(
            close(rotate(q, [1.0, 0.0, 0.0]), [1.0, 0.0, 0.0]) && close(rotate(q, [0.0, 1.0, 0.0]), [0.0, 1.0, 0.0])
        );
        // heading north, nose 30° up: forward is north and up
        let q = flu_to_enu_quaternion(0.0, d(30.0), 0.0);
        assert!(close(rotate(q, [1.0, 0.0, 0.0]), [0.0, d(30.0).cos(), d(30.0).sin()]));
        // heading north, right wing 20° down: the left wing (FLU y, pointing west) rises
        let q = flu_to_enu_quaternion(d(20.0), 0.0, 0.0);
        assert!(close(rotate(q, [0.0, 1.0, 0.0]), [-d(20.0).cos(), 0.0, d(20.0).sin()]));
    }

    #[test]
    fn a_solution_without_a_position_gives_no_location_and_sigma_goes_east_north_up() {
        let s = NavSolution { lat_rad: f64::NAN, ..Default::default() };
        assert!(location_fix(&s).is_none() && Poses::default().pose(&s).is_none());
        let s = NavSolution {
            t_ns: 1_500_000_001,
            lat_rad: 0.5,
            std_pos_ned_m: [1.0, 2.0, 3.0],
            vel_ned_m_s: [1.0, 2.0, 3.0],
            yaw_rad: -0.5,
            ..Default::default()
        };
        let f = location_fix(&s).unwrap();
        assert_eq!(f["timestamp"], json!({ "sec": 1, "nsec": 500_000_001 }));
        assert_eq!(f["position_covariance"][0], 4.0);
        assert_eq!(f["position_covariance"][4], 1.0);
        assert_eq!(f["position_covariance"][8], 9.0);
        assert_eq!(f["velocity"], json!({ "x": 2.0, "y": 1.0, "z": -3.0 }));
        assert!((f["heading"].as_f64().unwrap() - (std::f64::consts::TAU - 0.5)).abs() < 1e-12);
    }
}
