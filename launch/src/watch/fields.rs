//! Every message as named fields with units, as a person reads them (angles in degrees, as in
//! `solution.csv`; sequence numbers as the publisher's count): one line of text, or a CSV row
//! under a header whose column names carry the units.

use strapnav_msgs::{self as m, Message};

/// A unit: how text shows it, and the suffix of a CSV column in it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Unit {
    pub text: &'static str,
    pub csv: &'static str,
}

pub const NONE: Unit = Unit { text: "", csv: "" };
pub const S: Unit = Unit { text: "s", csv: "s" };
pub const M: Unit = Unit { text: "m", csv: "m" };
pub const M_S: Unit = Unit { text: "m/s", csv: "m_s" };
pub const M_S2: Unit = Unit { text: "m/s²", csv: "m_s2" };
pub const DEG: Unit = Unit { text: "°", csv: "deg" };
pub const DEG_S: Unit = Unit { text: "°/s", csv: "deg_s" };
pub const UT: Unit = Unit { text: "µT", csv: "ut" };
pub const PA: Unit = Unit { text: "Pa", csv: "pa" };
pub const CELSIUS: Unit = Unit { text: "°C", csv: "c" };

#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A number, shown in text with this many decimals (CSV: every digit).
    Num(f64, usize),
    Int(i64),
    Text(String),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    pub name: &'static str,
    pub unit: Unit,
    pub value: Value,
}

impl Field {
    /// `name: value unit`
    pub fn text(&self) -> String {
        let v = match &self.value {
            Value::Num(x, _) if x.is_nan() => "—".to_string(),
            Value::Num(x, digits) => format!("{x:.digits$}"),
            Value::Int(i) => i.to_string(),
            Value::Text(t) => t.clone(),
        };
        let space = if self.unit.text.is_empty() || self.unit.text.starts_with('°') { "" } else { " " };
        format!("{}: {v}{space}{}", self.name, self.unit.text)
    }

    /// The CSV column: `name_unit`.
    pub fn column(&self) -> String {
        if self.unit.csv.is_empty() { self.name.to_string() } else { format!("{}_{}", self.name, self.unit.csv) }
    }

    /// The CSV cell (empty for an absent value).
    pub fn cell(&self) -> String {
        match &self.value {
            Value::Num(x, _) if x.is_nan() => String::new(),
            Value::Num(x, _) => x.to_string(),
            Value::Int(i) => i.to_string(),
            // text cells hold no commas (names, codes)
            Value::Text(t) => t.replace(',', ";"),
        }
    }
}

/// A message as fields.
pub trait Fields: Message {
    fn fields(&self) -> Vec<Field>;
}

fn num(name: &'static str, unit: Unit, x: f64, digits: usize) -> Field {
    Field { name, unit, value: Value::Num(x, digits) }
}

fn int(name: &'static str, x: i64) -> Field {
    Field { name, unit: NONE, value: Value::Int(x) }
}

fn text(name: &'static str, t: impl Into<String>) -> Field {
    Field { name, unit: NONE, value: Value::Text(t.into()) }
}

fn three(out: &mut Vec<Field>, names: [&'static str; 3], unit: Unit, v: [f64; 3], digits: usize) {
    for (n, x) in names.into_iter().zip(v) {
        out.push(num(n, unit, x, digits));
    }
}

fn deg3(v: [f64; 3]) -> [f64; 3] {
    v.map(f64::to_degrees)
}

/// `t` and `seq`, every message's first two fields.
fn head<T: Message>(msg: &T) -> Vec<Field> {
    vec![num("t", S, msg.t_ns() as f64 / 1e9, 3), int("seq", m::seq_counter(msg.seq()) as i64)]
}

fn name_of(names: &[&str], code: u32) -> String {
    names.get(code as usize).map(|s| s.to_string()).unwrap_or_else(|| format!("code {code}"))
}

const VEL: [&str; 3] = ["vn", "ve", "vd"];
const XYZ_G: [&str; 3] = ["gx", "gy", "gz"];
const XYZ_A: [&str; 3] = ["ax", "ay", "az"];

impl Fields for m::ImuSample {
    fn fields(&self) -> Vec<Field> {
        let mut f = head(self);
        three(&mut f, XYZ_G, DEG_S, deg3(self.gyro_rad_s), 4);
        three(&mut f, XYZ_A, M_S2, self.accel_m_s2, 4);
        f
    }
}

impl Fields for m::GpsFix {
    fn fields(&self) -> Vec<Field> {
        let mut f = head(self);
        f.push(text("fix", if self.fix == 1 { "valid" } else { "none" }));
        f.push(num("lat", DEG, self.lat_rad.to_degrees(), 7));
        f.push(num("lon", DEG, self.lon_rad.to_degrees(), 7));
        f.push(num("h", M, self.h_m, 2));
        three(&mut f, VEL, M_S, self.vel_ned_m_s, 3);
        f.push(num("hacc", M, self.hacc_m, 2));
        f.push(num("vacc", M, self.vacc_m, 2));
        f.push(num("sacc", M_S, self.sacc_m_s, 3));
        f
    }
}

impl Fields for m::BaroSample {
    fn fields(&self) -> Vec<Field> {
        let mut f = head(self);
        f.push(num("pressure", PA, self.pressure_pa, 1));
        f.push(num("temperature", CELSIUS, self.temperature_c, 1));
        f
    }
}

impl Fields for m::MagSample {
    fn fields(&self) -> Vec<Field> {
        let mut f = head(self);
        three(&mut f, ["mx", "my", "mz"], UT, self.flux_ut, 3);
        f
    }
}

/// Roll, pitch, yaw (deg, yaw 0..360) of a body-to-NED quaternion [w, x, y, z].
fn euler_deg(q: [f64; 4]) -> [f64; 3] {
    let [w, x, y, z] = q;
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    [roll.to_degrees(), pitch.to_degrees(), yaw.to_degrees().rem_euclid(360.0)]
}

impl Fields for m::InsState {
    fn fields(&self) -> Vec<Field> {
        let mut f = head(self);
        f.push(text("phase", name_of(&m::phase::NAMES, self.phase)));
        f.push(int("align_epoch", i64::from(self.align_epoch)));
        f.push(text("stationary", if self.stationary == 1 { "yes" } else { "no" }));
        f.push(num("lat", DEG, self.lat_rad.to_degrees(), 7));
        f.push(num("lon", DEG, self.lon_rad.to_degrees(), 7));
        f.push(num("h", M, self.h_m, 3));
        three(&mut f, VEL, M_S, self.vel_ned_m_s, 3);
        three(&mut f, ["roll", "pitch", "yaw"], DEG, euler_deg(self.q_bn), 3);
        three(&mut f, ["fx", "fy", "fz"], M_S2, self.f_b, 4);
        three(&mut f, ["wx", "wy", "wz"], DEG_S, deg3(self.w_b), 4);
        f.push(num("dt", S, self.dt_s, 4));
        three(&mut f, ["bgx", "bgy", "bgz"], DEG_S, deg3(self.gyro_bias_rad_s), 5);
        three(&mut f, ["bax", "bay", "baz"], M_S2, self.accel_bias_m_s2, 5);
        three(&mut f, ["sgx", "sgy", "sgz"], NONE, self.gyro_scale, 5);
        f.push(num("baro_reference", M, self.baro_reference_m, 2));
        f.push(int("applied_through", m::seq_counter(self.applied_through) as i64));
        f
    }
}

/// The 18 values of a correction: δp NED (m), δv NED (m/s), δψ (°), δb_g (°/s), δb_a (m/s²), δs_g.
fn correction(out: &mut Vec<Field>, names: &[[&'static str; 3]; 6], c: &[f64; 18]) {
    let units = [(M, 4), (M_S, 4), (DEG, 5), (DEG_S, 6), (M_S2, 6), (NONE, 6)];
    for (k, (names, (unit, digits))) in names.iter().zip(units).enumerate() {
        let v = [c[3 * k], c[3 * k + 1], c[3 * k + 2]];
        let v = if k == 2 || k == 3 { deg3(v) } else { v };
        three(out, *names, unit, v, digits);
    }
}

const CORRECTION: [[&str; 3]; 6] = [
    ["dp_n", "dp_e", "dp_d"],
    ["dv_n", "dv_e", "dv_d"],
    ["dpsi_n", "dpsi_e", "dpsi_d"],
    ["dbg_x", "dbg_y", "dbg_z"],
    ["dba_x", "dba_y", "dba_z"],
    ["dsg_x", "dsg_y", "dsg_z"],
];
const OFFSET: [[&str; 3]; 6] = [
    ["op_n", "op_e", "op_d"],
    ["ov_n", "ov_e", "ov_d"],
    ["opsi_n", "opsi_e", "opsi_d"],
    ["obg_x", "obg_y", "obg_z"],
    ["oba_x", "oba_y", "oba_z"],
    ["osg_x", "osg_y", "osg_z"],
];

impl Fields for m::EkfOutput {
    fn fields(&self) -> Vec<Field> {
        let mut f = head(self);
        f.push(num("progress", S, self.progress_ns as f64 / 1e9, 3));
        f.push(int("output_seq", self.output_seq as i64));
        f.push(text(
            "gps",
            if self.gps_fused == 1 {
                "fused"
            } else if self.gps_rejected == 1 {
                "rejected"
            } else {
                "-"
            },
        ));
        f.push(text("diverged", if self.diverged == 1 { "yes" } else { "no" }));
        correction(&mut f, &CORRECTION, &self.correction);
        correction(&mut f, &OFFSET, &self.output_offset);
        three(&mut f, ["std_n", "std_e", "std_d"], M, self.std_pos_ned_m, 3);
        three(&mut f, ["std_vn", "std_ve", "std_vd"], M_S, self.std_vel_ned_m_s, 4);
        three(&mut f, ["std_psi_n", "std_psi_e", "std_psi_d"], DEG, deg3(self.std_att_rad), 4);
        three(&mut f, ["std_bg_x", "std_bg_y", "std_bg_z"], DEG_S, deg3(self.std_gyro_bias_rad_s), 5);
        three(&mut f, ["std_ba_x", "std_ba_y", "std_ba_z"], M_S2, self.std_accel_bias_m_s2, 5);
        f.push(num("lead", S, self.lead_s, 3));
        f
    }
}

impl Fields for m::NavSolution {
    fn fields(&self) -> Vec<Field> {
        let mut f = head(self);
        f.push(text("phase", name_of(&m::phase::NAMES, self.phase)));
        f.push(num("lat", DEG, self.lat_rad.to_degrees(), 7));
        f.push(num("lon", DEG, self.lon_rad.to_degrees(), 7));
        f.push(num("h", M, self.h_m, 3));
        three(&mut f, VEL, M_S, self.vel_ned_m_s, 3);
        let yaw = self.yaw_rad.to_degrees().rem_euclid(360.0);
        three(&mut f, ["roll", "pitch", "yaw"], DEG, [self.roll_rad.to_degrees(), self.pitch_rad.to_degrees(), yaw], 3);
        three(&mut f, ["std_n", "std_e", "std_d"], M, self.std_pos_ned_m, 3);
        three(&mut f, ["std_vn", "std_ve", "std_vd"], M_S, self.std_vel_ned_m_s, 4);
        three(&mut f, ["std_psi_n", "std_psi_e", "std_psi_d"], DEG, deg3(self.std_att_ned_rad), 4);
        f.push(text("faults", strapnav_io::faults::names(self.faults)));
        f
    }
}

impl Fields for m::ModeChange {
    fn fields(&self) -> Vec<Field> {
        let mut f = head(self);
        f.push(text("mode", name_of(&m::mode::NAMES, self.mode)));
        f.push(text("reason", name_of(&m::reason::NAMES, self.reason)));
        let why = strapnav_node::convert::reason_of(self.reason).map(|r| r.describe()).unwrap_or("unknown reason code");
        f.push(text("why", why));
        f
    }
}

impl Fields for m::Health {
    fn fields(&self) -> Vec<Field> {
        let mut f = head(self);
        let event = match m::health_event::NAMES.get(self.event as usize) {
            Some(name) if !name.is_empty() => name.to_string(),
            _ => format!("event {}", self.event),
        };
        f.push(text("event", event));
        f.push(int("pid", i64::from(self.pid)));
        f.push(text("node", self.node_name()));
        f
    }
}

impl Fields for m::RunStatus {
    fn fields(&self) -> Vec<Field> {
        let mut f = head(self);
        f.push(text("mode", name_of(&m::mode::NAMES, self.mode)));
        f.push(text("gps", name_of(&m::gps_state::NAMES, self.gps)));
        let last = if self.last_fix_ns == i64::MIN { f64::NAN } else { self.last_fix_ns as f64 / 1e9 };
        f.push(num("last_fix", S, last, 3));
        f
    }
}

impl Fields for m::RunStart {
    fn fields(&self) -> Vec<Field> {
        let mut f = head(self);
        f.push(int("epoch_mono_ns", self.epoch_mono_ns));
        f.push(num("speed", NONE, self.speed, 2));
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_solution_reads_in_degrees_with_units_and_its_own_count() {
        let s = m::NavSolution {
            t_ns: 12_345_000_000,
            seq: (7 << m::SEQ_COUNTER_BITS) + 42,
            phase: m::phase::NAVIGATING,
            lat_rad: 45f64.to_radians(),
            yaw_rad: -90f64.to_radians(),
            std_pos_ned_m: [f64::NAN; 3],
            ..Default::default()
        };
        let f = s.fields();
        let line: Vec<String> = f.iter().map(Field::text).collect();
        assert_eq!(line[0], "t: 12.345 s");
        assert_eq!(line[1], "seq: 42");
        assert_eq!(line[2], "phase: NAVIGATING");
        assert_eq!(line[3], "lat: 45.0000000°");
        assert!(line.contains(&"yaw: 270.000°".to_string()), "{line:?}");
        assert!(line.contains(&"std_n: — m".to_string()), "{line:?}");
        let columns: Vec<String> = f.iter().map(Field::column).collect();
        assert_eq!(&columns[..4], ["t_s", "seq", "phase", "lat_deg"]);
        assert_eq!(f[0].cell(), "12.345");
    }

    #[test]
    fn every_topic_has_unique_columns() {
        let sets = [
            m::ImuSample::default().fields(),
            m::GpsFix::default().fields(),
            m::InsState::default().fields(),
            m::EkfOutput::default().fields(),
            m::NavSolution::default().fields(),
            m::ModeChange::default().fields(),
        ];
        for f in sets {
            let mut c: Vec<String> = f.iter().map(Field::column).collect();
            let n = c.len();
            c.sort();
            c.dedup();
            assert_eq!(c.len(), n, "{c:?}");
            assert!(!c.iter().any(|x| x.contains('?')));
        }
    }
}
