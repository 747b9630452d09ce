//! The simulator's IMU is the exact inverse of the navigation equations: an error-free dataset
//! integrated by a straightforward strapdown mechanization (written here, independent of the
//! navigation core) follows the truth to centimetres over the whole 900 s paper run.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use strapnav_earth::{earth_rate_ned, normal_gravity, radii, transport_rate_ned};
use strapnav_sim::{Scenario, SensorSet, Simulation};

/// The rotation by rotation vector φ.
fn rot(phi: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_scaled_axis(*phi)
}

struct Ins {
    lat: f64,
    lon: f64,
    h: f64,
    v: Vector3<f64>,
    v_prev: Vector3<f64>,
    /// body-to-NED attitude (a unit quaternion stays a rotation, a multiplied DCM drifts)
    q_bn: UnitQuaternion<f64>,
    prev_dtheta: Vector3<f64>,
    prev_dv: Vector3<f64>,
}

impl Ins {
    fn step(&mut self, dtheta: Vector3<f64>, dv: Vector3<f64>, dt: f64) {
        // mid-interval navigation quantities, extrapolated from the last two epochs
        let v_mid = self.v + 0.5 * (self.v - self.v_prev);
        let (r_m, _) = radii(self.lat);
        let h_mid = self.h - 0.5 * v_mid.z * dt;
        let lat_mid = self.lat + 0.5 * v_mid.x / (r_m + h_mid) * dt;
        let w_ie = earth_rate_ned(lat_mid);
        let w_en = transport_rate_ned(lat_mid, h_mid, &v_mid);
        let zeta = (w_ie + w_en) * dt;

        // velocity: rotation + sculling, navigation-frame rotation, gravity and Coriolis
        let dv_b = dv + 0.5 * dtheta.cross(&dv) + (self.prev_dtheta.cross(&dv) + self.prev_dv.cross(&dtheta)) / 12.0;
        let dv_n = (Matrix3::identity() - 0.5 * zeta.cross_matrix()) * (self.q_bn * dv_b);
        let g = Vector3::new(0.0, 0.0, normal_gravity(lat_mid, h_mid));
        let v_new = self.v + dv_n + (g - (2.0 * w_ie + w_en).cross(&v_mid)) * dt;

        // attitude: body rotation vector with the two-sample coning term, nav-frame rotation
        let phi = dtheta + self.prev_dtheta.cross(&dtheta) / 12.0;
        self.q_bn = rot(&(-zeta)) * self.q_bn * rot(&phi);

        // position: trapezoidal
        let v_avg = 0.5 * (self.v + v_new);
        let h_new = self.h - v_avg.z * dt;
        let h_avg = 0.5 * (self.h + h_new);
        let lat_new = self.lat + v_avg.x / (r_m + h_avg) * dt;
        let (_, r_n_mid) = radii(0.5 * (self.lat + lat_new));
        self.lon += v_avg.y / ((r_n_mid + h_avg) * (0.5 * (self.lat + lat_new)).cos()) * dt;
        self.lat = lat_new;
        self.h = h_new;
        self.v_prev = self.v;
        self.v = v_new;
        self.prev_dtheta = dtheta;
        self.prev_dv = dv;
    }
}

#[test]
fn error_free_dataset_integrates_back_to_the_truth_within_centimetres() {
    let mut s = Scenario::paper();
    s.scenario.perfect = true;
    let sensors = SensorSet { imu: true, gps: false, baro: false, mag: false };
    let mut sim = Simulation::new(&s, 1, sensors).unwrap();
    let e0 = sim.next_epoch().unwrap().unwrap();
    let t0 = e0.truth;
    let c0 = Rotation3::from_euler_angles(t0.roll_deg.to_radians(), t0.pitch_deg.to_radians(), t0.yaw_deg.to_radians());
    let v0 = Vector3::from(t0.vel_ned_m_s);
    let mut ins = Ins {
        lat: t0.lat_deg.to_radians(),
        lon: t0.lon_deg.to_radians(),
        h: t0.h_m,
        v: v0,
        v_prev: v0,
        q_bn: UnitQuaternion::from_rotation_matrix(&c0),
        prev_dtheta: Vector3::zeros(),
        prev_dv: Vector3::zeros(),
    };
    let dt = 1.0 / s.scenario.imu_rate_hz as f64;
    let (mut max_h, mut max_v, mut max_att, mut max_d) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut n = 0;
    let mut first = true;
    while let Some(e) = sim.next_epoch().unwrap() {
        let imu = e.imu.unwrap();
        let (dth, dv) = (Vector3::from(imu.gyro_rad_s) * dt, Vector3::from(imu.accel_m_s2) * dt);
        if first {
            // no previous interval: seed the coning/sculling memory with this one (constant rates)
            ins.prev_dtheta = dth;
            ins.prev_dv = dv;
            first = false;
        }
        ins.step(dth, dv, dt);
        n += 1;
        let t = e.truth;
        let (r_m, r_n) = radii(ins.lat);
        let dn = (ins.lat - t.lat_deg.to_radians()) * (r_m + t.h_m);
        let de = (ins.lon - t.lon_deg.to_radians()) * (r_n + t.h_m) * ins.lat.cos();
        max_h = max_h.max(dn.hypot(de));
        max_d = max_d.max((ins.h - t.h_m).abs());
        max_v = max_v.max((ins.v - Vector3::from(t.vel_ned_m_s)).norm());
        let c_true =
            Rotation3::from_euler_angles(t.roll_deg.to_radians(), t.pitch_deg.to_radians(), t.yaw_deg.to_radians());
        let q_err = ins.q_bn * UnitQuaternion::from_rotation_matrix(&c_true).inverse();
        max_att = max_att.max(q_err.angle());
    }
    assert_eq!(n, 90_000);
    println!("max horizontal {max_h:.4} m, height {max_d:.4} m, velocity {max_v:.2e} m/s, attitude {max_att:.2e} rad");
    // measured: 6.5 mm, 1.9e-5 m/s, 1.1e-9 rad, 0.1 mm; the bounds leave room for the
    // reference mechanization's own (second-order) algorithm error, nothing more
    assert!(max_h < 0.02, "horizontal error {max_h} m");
    assert!(max_v < 1e-4, "velocity error {max_v} m/s");
    assert!(max_att < 1e-8, "attitude error {max_att} rad");
    // the free vertical channel is unstable (time constant ~9.5 min) but starts from numerical noise
    assert!(max_d < 0.01, "height error {max_d} m");
}
