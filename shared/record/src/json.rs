//! The recording's message encoding: JSON, one object per message with the fields of its C
//! layout by name (docs/clients.md), and a JSON Schema per message type derived from that
//! same serialisation, so the schema can never disagree with the messages.
//!
//! JSON has no NaN: an absent value (NaN, or any non-finite number) is written `null` and
//! read back as NaN.

use serde::Serialize;
use serde::de::value::{MapDeserializer, SeqDeserializer};
use serde::de::{DeserializeOwned, Deserializer, IntoDeserializer, Visitor};
use serde_json::{Map, Value, json};

/// A message as its JSON object.
pub fn to_json<M: Serialize>(m: &M) -> Result<Vec<u8>, serde_json::Error> {
    serde_json::to_vec(m)
}

/// A message from its JSON object (`null` → NaN).
pub fn from_json<M: DeserializeOwned>(bytes: &[u8]) -> Result<M, serde_json::Error> {
    let v: Value = serde_json::from_slice(bytes)?;
    M::deserialize(NanDe(v))
}

/// The JSON Schema (draft 2020-12) of `M`'s objects, titled with its type name: every field
/// required, integers as integers, floating-point values as numbers or `null` (absent), arrays
/// with their fixed length.
pub fn schema<M: Serialize + Default>(type_name: &str) -> Result<Vec<u8>, serde_json::Error> {
    let sample = serde_json::to_value(M::default())?;
    let mut s = describe(&sample);
    if let Value::Object(o) = &mut s {
        o.insert("$schema".into(), json!("https://json-schema.org/draft/2020-12/schema"));
        o.insert("title".into(), json!(type_name));
        o.insert(
            "description".into(),
            json!(
                "strapnav message, fields as in its C layout (docs/clients.md): NED navigation frame, FRD body \
                 frame, SI units and radians unless a name says otherwise; null: absent (NaN)"
            ),
        );
    }
    serde_json::to_vec_pretty(&s)
}

fn describe(v: &Value) -> Value {
    match v {
        Value::Object(fields) => {
            let props: Map<String, Value> = fields.iter().map(|(k, f)| (k.clone(), describe(f))).collect();
            let required: Vec<Value> = fields.keys().map(|k| json!(k)).collect();
            json!({ "type": "object", "properties": props, "required": required, "additionalProperties": false })
        }
        Value::Array(items) => {
            let item = items.first().map(describe).unwrap_or(json!({}));
            json!({ "type": "array", "items": item, "minItems": items.len(), "maxItems": items.len() })
        }
        Value::Number(n) if n.is_f64() => json!({ "type": ["number", "null"] }),
        Value::Number(n) if n.is_u64() => json!({ "type": "integer", "minimum": 0 }),
        Value::Number(_) => json!({ "type": "integer" }),
        Value::Bool(_) => json!({ "type": "boolean" }),
        Value::String(_) => json!({ "type": "string" }),
        Value::Null => json!({ "type": ["number", "null"] }),
    }
}

/// A JSON value as a deserializer that reads `null` as NaN (the only thing our messages write
/// as `null`).
struct NanDe(Value);

impl<'de> IntoDeserializer<'de, serde_json::Error> for NanDe {
    type Deserializer = Self;
    fn into_deserializer(self) -> Self {
        self
    }
}

impl<'de> Deserializer<'de> for NanDe {
    type Error = serde_json::Error;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, Self::Error> {
        match self.0 {
            Value::Null => visitor.visit_f64(f64::NAN),
            Value::Array(items) => {
                let mut seq = SeqDeserializer::new(items.into_iter().map(NanDe));
                let v = visitor.visit_seq(&mut seq)?;
                seq.end()?;
                Ok(v)
            }
            Value::Object(fields) => {
                let mut map = MapDeserializer::new(fields.into_iter().map(|(k, v)| (k, NanDe(v))));
                let v = visitor.visit_map(&mut map)?;
                map.end()?;
                Ok(v)
            }
            other => other.deserialize_any(visitor),
        }
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf option unit
        unit_struct newtype_struct seq tuple tuple_struct map struct enum identifier ignored_any
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use strapnav_msgs::{EkfOutput, GpsFix, NavSolution};

    #[test]
    fn messages_round_trip_through_json_with_nan_as_null() {
        let fix = GpsFix {
            t_ns: -5,
            seq: u64::MAX,
            fix: 1,
            lat_rad: 0.7816,
            vel_ned_m_s: [f64::NAN, 1.5, -0.25],
            hacc_m: f64::NAN,
            ..Default::default()
        };
        let bytes = to_json(&fix).unwrap();
        let text = String::from_utf8(bytes.clone()).unwrap();
        assert!(text.contains("\"vel_ned_m_s\":[null,1.5,-0.25]") && text.contains("\"hacc_m\":null"), "{text}");
        let back: GpsFix = from_json(&bytes).unwrap();
        assert_eq!((back.t_ns, back.seq, back.fix, back.lat_rad), (-5, u64::MAX, 1, 0.7816));
        assert!(back.vel_ned_m_s[0].is_nan() && back.hacc_m.is_nan() && back.vel_ned_m_s[1] == 1.5);
        let ekf = EkfOutput { correction: [0.125; 18], ..Default::default() };
        assert_eq!(from_json::<EkfOutput>(&to_json(&ekf).unwrap()).unwrap(), ekf);
    }

    #[test]
    fn a_schema_has_every_field_and_its_shape() {
        let s: Value = serde_json::from_slice(&schema::<NavSolution>("strapnav::NavSolution::v3").unwrap()).unwrap();
        assert_eq!(s["title"], "strapnav::NavSolution::v3");
        assert_eq!(s["properties"]["t_ns"]["type"], "integer");
        assert_eq!(s["properties"]["q_bn"]["maxItems"], 4);
        assert_eq!(s["properties"]["lat_rad"]["type"], json!(["number", "null"]));
        assert_eq!(s["required"].as_array().map(Vec::len), Some(17));
    }

    #[test]
    fn a_wrong_object_is_an_error_not_a_default() {
        assert!(from_json::<GpsFix>(br#"{"t_ns": 1}"#).is_err());
        assert!(from_json::<GpsFix>(b"[1, 2]").is_err());
        assert!(from_json::<GpsFix>(b"not json").is_err());
    }
}

#[cfg(test)]
mod properties {
    use super::*;
    use proptest::prelude::*;
    use strapnav_msgs::ImuSample;

    proptest! {
        /// Every finite f64 and every integer comes back bit for bit; non-finite values as NaN.
        #[test]
        fn imu_samples_round_trip_exactly(t in any::<i64>(), seq in any::<u64>(), g in proptest::array::uniform3(any::<f64>()), a in proptest::array::uniform3(any::<f64>())) {
            let m = ImuSample { t_ns: t, seq, gyro_rad_s: g, accel_m_s2: a, ..Default::default() };
            let back: ImuSample = from_json(&to_json(&m).unwrap()).unwrap();
            prop_assert_eq!((back.t_ns, back.seq), (t, seq));
            for (x, y) in g.iter().chain(&a).zip(back.gyro_rad_s.iter().chain(&back.accel_m_s2)) {
                if x.is_finite() { prop_assert_eq!(x.to_bits(), y.to_bits()); } else { prop_assert!(y.is_nan()); }
            }
        }

        /// Any bytes: an error or a message, never a panic.
        #[test]
        fn any_bytes_are_an_answer(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
            let _ = from_json::<ImuSample>(&bytes);
        }
    }
}
