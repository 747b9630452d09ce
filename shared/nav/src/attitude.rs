//! Attitude helpers: the body-to-NED quaternion `q_bn`, ZYX Euler angles, small rotations.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// Roll, pitch, yaw (rad, ZYX) of a body-to-NED rotation; yaw in (−π, π].
pub fn euler(q_bn: &UnitQuaternion<f64>) -> (f64, f64, f64) {
    q_bn.euler_angles()
}

/// The body-to-NED rotation of roll, pitch, yaw (rad, ZYX).
pub fn from_euler(roll: f64, pitch: f64, yaw: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(roll, pitch, yaw)
}

/// The rotation by rotation vector `phi` (rad).
pub fn rotation(phi: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(*phi)
}

/// Skew-symmetric matrix [v×].
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    v.cross_matrix()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pitch_up_is_positive_and_yaw_east_is_ninety_degrees() {
        let q = from_euler(0.0, 0.1, std::f64::consts::FRAC_PI_2);
        // the body x axis (forward) points east and up
        let x = q * Vector3::x();
        assert!(x.y > 0.99 && x.z < 0.0, "{x}");
        let (r, p, y) = euler(&q);
        assert!(r.abs() < 1e-12 && (p - 0.1).abs() < 1e-12 && (y - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }
}
