//! The C layouts in `docs/clients.md` are what outside clients build from: every struct there
//! must have the size, the field names and the field offsets of the Rust message, as a C
//! compiler lays it out.

use core::mem::{offset_of, size_of};
use strapnav_msgs::*;

/// (struct name in the doc, size, [(field, offset)]) of every message.
macro_rules! layout {
    ($t:ident { $($f:ident),* $(,)? }) => {
        (stringify!($t), size_of::<$t>(), vec![$((stringify!($f), offset_of!($t, $f))),*])
    };
}

/// A struct's name, size and (field, offset) list.
type Layout = (&'static str, usize, Vec<(&'static str, usize)>);

fn rust_layouts() -> Vec<Layout> {
    vec![
        layout!(ImuSample { t_ns, seq, flags, _reserved, gyro_rad_s, accel_m_s2 }),
        layout!(GpsFix { t_ns, seq, flags, fix, lat_rad, lon_rad, h_m, vel_ned_m_s, hacc_m, vacc_m, sacc_m_s }),
        layout!(BaroSample { t_ns, seq, flags, _reserved, pressure_pa, temperature_c }),
        layout!(MagSample { t_ns, seq, flags, _reserved, flux_ut }),
        layout!(InsState {
            t_ns,
            seq,
            flags,
            phase,
            align_epoch,
            stationary,
            lat_rad,
            lon_rad,
            h_m,
            vel_ned_m_s,
            q_bn,
            f_b,
            w_b,
            dt_s,
            gyro_bias_rad_s,
            accel_bias_m_s2,
            gyro_scale,
            baro_reference_m,
            applied_through,
            held_s,
            align_s,
            faults,
            heading_source
        }),
        layout!(EkfOutput {
            t_ns,
            seq,
            flags,
            gps_rejected,
            gps_fused,
            diverged,
            progress_ns,
            output_seq,
            correction,
            output_offset,
            std_pos_ned_m,
            std_vel_ned_m_s,
            std_att_rad,
            std_gyro_bias_rad_s,
            std_accel_bias_m_s2,
            faults,
            _reserved,
            lead_s,
            lead_d_vel_ned_m_s,
            lead_d_att_ned_rad
        }),
        layout!(NavSolution {
            t_ns,
            seq,
            flags,
            phase,
            lat_rad,
            lon_rad,
            h_m,
            vel_ned_m_s,
            q_bn,
            roll_rad,
            pitch_rad,
            yaw_rad,
            std_pos_ned_m,
            std_vel_ned_m_s,
            std_att_ned_rad,
            faults,
            _reserved
        }),
        layout!(ModeChange { t_ns, seq, flags, mode, reason, _reserved }),
        layout!(Health { t_ns, seq, flags, event, pid, _reserved, node }),
        layout!(RunStatus { t_ns, seq, flags, mode, gps, _reserved, last_fix_ns }),
        layout!(RunStart { t_ns, seq, flags, _reserved, epoch_mono_ns, speed }),
        layout!(Ack { t_ns, seq, flags, topic, node, received }),
    ]
}

/// A C struct of the doc: its name, its declared size, and its fields (name, offset) as C lays
/// them out, with its computed size.
struct CStruct {
    name: String,
    declared_size: usize,
    fields: Vec<(String, usize)>,
    size: usize,
}

fn c_structs(doc: &str) -> Vec<CStruct> {
    let mut out = Vec::new();
    let mut current: Option<(CStruct, usize, usize)> = None; // (struct, offset, max align)
    for line in doc.lines() {
        let code = line.split("//").next().unwrap_or("").trim();
        if let Some(rest) = code.strip_prefix("struct ") {
            let name = rest.trim_end_matches('{').trim().to_string();
            let declared_size = line
                .split(", ")
                .nth(1)
                .and_then(|s| s.trim().strip_suffix(" bytes"))
                .and_then(|n| n.parse().ok())
                .unwrap_or(0);
            current = Some((CStruct { name, declared_size, fields: Vec::new(), size: 0 }, 0, 1));
            continue;
        }
        let Some((s, offset, max_align)) = current.as_mut() else { continue };
        if code.starts_with("};") {
            let (mut s, offset, align) = current.take().unwrap();
            s.size = offset.div_ceil(align) * align;
            out.push(s);
            continue;
        }
        let Some(decl) = code.strip_suffix(';') else { continue };
        let (ty, name) = decl.split_once(char::is_whitespace).unwrap();
        let size = match ty {
            "int64_t" | "uint64_t" | "double" => 8,
            "uint32_t" | "int32_t" => 4,
            "uint8_t" => 1,
            other => panic!("{}: unknown C type {other}", s.name),
        };
        let name = name.trim();
        let (name, count) = match name.split_once('[') {
            Some((n, c)) => (n, c.trim_end_matches(']').parse::<usize>().unwrap()),
            None => (name, 1),
        };
        *offset = offset.div_ceil(size) * size;
        s.fields.push((name.to_string(), *offset));
        *offset += size * count;
        *max_align = (*max_align).max(size);
    }
    out
}

#[test]
fn the_documented_c_layouts_are_the_messages() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/clients.md")).unwrap();
    let documented = c_structs(&doc);
    let rust = rust_layouts();
    assert_eq!(documented.len(), rust.len(), "every message is documented, once");
    for (name, size, fields) in rust {
        let c = documented.iter().find(|c| c.name == name).unwrap_or_else(|| panic!("{name} is not documented"));
        assert_eq!(c.size, size, "{name}: C size");
        assert_eq!(c.declared_size, size, "{name}: the size the doc states");
        let c_fields: Vec<(&str, usize)> = c.fields.iter().map(|(n, o)| (n.as_str(), *o)).collect();
        assert_eq!(c_fields, fields, "{name}: fields and offsets");
    }
}

#[test]
fn the_documented_type_names_are_the_messages() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/clients.md")).unwrap();
    use iceoryx2::prelude::ZeroCopySend;
    // SAFETY: `type_name` returns the name given in the derive; nothing is read or written
    let names = unsafe {
        [
            ("ImuSample", ImuSample::type_name()),
            ("GpsFix", GpsFix::type_name()),
            ("BaroSample", BaroSample::type_name()),
            ("MagSample", MagSample::type_name()),
            ("InsState", InsState::type_name()),
            ("EkfOutput", EkfOutput::type_name()),
            ("NavSolution", NavSolution::type_name()),
            ("ModeChange", ModeChange::type_name()),
            ("Health", Health::type_name()),
            ("RunStatus", RunStatus::type_name()),
            ("RunStart", RunStart::type_name()),
            ("Ack", Ack::type_name()),
        ]
    };
    for (name, type_name) in names {
        assert!(doc.contains(&format!("struct {name} {{ ")) || doc.contains(&format!("struct {name} {{")), "{name}");
        assert!(doc.contains(&format!("// {type_name}, ")), "{name}: its type name {type_name} is not in the doc");
    }
}
