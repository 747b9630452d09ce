//! Configuration keys as a person meets them in an error message: where a key was given (the
//! command line, or a file and line), the unit its name says, the shape its value must have,
//! and the known key nearest a misspelt one. Used for the navigation configuration and for the
//! launch profiles alike.

use std::collections::BTreeMap;

/// Where a value came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Origin {
    /// `--set KEY=VALUE`
    CommandLine,
    /// A TOML file, at a line (1-based; 0: the file as a whole).
    File { path: String, line: usize },
}

impl Origin {
    /// The prefix of a message about `key = value` from here: `--set key=value` or
    /// `file:line: key = value`.
    pub fn about(&self, key: &str, value: &str) -> String {
        match self {
            Origin::CommandLine => format!("--set {key}={value}"),
            Origin::File { path, line: 0 } => format!("{path}: {key} = {value}"),
            Origin::File { path, line } => format!("{path}:{line}: {key} = {value}"),
        }
    }

    /// The prefix of a message about `key` alone.
    pub fn about_key(&self, key: &str) -> String {
        match self {
            Origin::CommandLine => format!("--set {key}"),
            Origin::File { path, line: 0 } => format!("{path}: {key}"),
            Origin::File { path, line } => format!("{path}:{line}: {key}"),
        }
    }
}

/// The line (1-based) of byte `offset` in `text`.
pub fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())].iter().filter(|b| **b == b'\n').count() + 1
}

/// Every key of a TOML document by its dotted path (`sources.imu.seed`), with the line where
/// it is written; tables too (`sources.imu`, at their header or first key). Arrays of tables
/// are indexed (`process.0.name`). Empty when the text does not parse.
pub fn key_lines(text: &str) -> BTreeMap<String, usize> {
    use toml::de::{DeTable, DeValue};
    fn walk(text: &str, prefix: &str, table: &DeTable<'_>, out: &mut BTreeMap<String, usize>) {
        for (k, v) in table {
            let key = if prefix.is_empty() { k.get_ref().to_string() } else { format!("{prefix}.{}", k.get_ref()) };
            out.entry(key.clone()).or_insert_with(|| line_of(text, k.span().start));
            match v.get_ref() {
                DeValue::Table(t) => walk(text, &key, t, out),
                DeValue::Array(items) => {
                    for (i, item) in items.iter().enumerate() {
                        if let DeValue::Table(t) = item.get_ref() {
                            let indexed = format!("{key}.{i}");
                            out.entry(indexed.clone()).or_insert_with(|| line_of(text, item.span().start));
                            walk(text, &indexed, t, out);
                        }
                    }
                }
                _ => {}
            }
        }
    }
    let mut out = BTreeMap::new();
    if let Ok(doc) = DeTable::parse(text) {
        walk(text, "", doc.get_ref(), &mut out);
    }
    out
}

/// The line of `key` in a document's [`key_lines`], or of its nearest enclosing table.
pub fn line_in(lines: &BTreeMap<String, usize>, key: &str) -> usize {
    let mut k = key;
    loop {
        if let Some(l) = lines.get(k) {
            return *l;
        }
        match k.rfind('.') {
            Some(i) => k = &k[..i],
            None => return 0,
        }
    }
}

/// The known key nearest `key`, if it is close enough to be what was meant (a typo, a
/// forgotten or swapped letter, a wrong section).
pub fn nearest<'a>(key: &str, known: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let leaf = |k: &'a str| k.rsplit('.').next().unwrap_or(k);
    let want_leaf = key.rsplit('.').next().unwrap_or(key);
    known
        .into_iter()
        .map(|k| {
            // the whole key, or its last part alone (the right name in the wrong section)
            let d = strsim::damerau_levenshtein(key, k).min(strsim::damerau_levenshtein(want_leaf, leaf(k)) + 1);
            (d, k)
        })
        .filter(|(d, k)| *d <= (k.len().min(key.len()) / 3).max(2))
        .min_by_key(|(d, k)| (*d, k.len()))
        .map(|(_, k)| k)
}

/// The known name nearest `name` in a short list of names (models, kinds): one it begins, or
/// whose first four characters it shares (a typo keeps a name's beginning: "consuer" is meant
/// for consumer-mems), else as [`nearest`].
pub fn nearest_name<'a>(name: &str, known: &[&'a str]) -> Option<&'a str> {
    let head = |t: &str| t.chars().take(4).collect::<String>();
    (!name.is_empty())
        .then(|| known.iter().copied().find(|m| m.starts_with(name) || head(m) == head(name)))
        .flatten()
        .or_else(|| nearest(name, known.iter().copied()))
}

/// `; did you mean X?` or nothing.
pub fn did_you_mean(suggestion: Option<&str>) -> String {
    suggestion.map(|s| format!("; did you mean {s}?")).unwrap_or_default()
}

/// The unit a key's name gives by the project's suffix convention (`…_s`, `…_m_s2`, `…_deg`),
/// for messages; `None` for keys without one (counts, flags, ratios, names).
pub fn unit_of(key: &str) -> Option<&'static str> {
    const SUFFIXES: [(&str, &str); 22] = [
        ("_m_s2_sqrt_s", "m/s²/√s"),
        ("_m_s_sqrt_s", "m/s/√s"),
        ("_deg_s_sqrt_s", "°/s/√s"),
        ("_deg_sqrt_s", "°/√s"),
        ("_m_sqrt_s", "m/√s"),
        ("_deg_s2", "°/(m/s²)"),
        ("_m_s2", "m/s²"),
        ("_m_s", "m/s"),
        ("_rad_s", "rad/s"),
        ("_deg_s", "°/s"),
        ("_deg", "°"),
        ("_rad", "rad"),
        ("_ut", "µT"),
        ("_hz", "Hz"),
        ("_pa", "Pa"),
        ("_ms", "ms"),
        ("_s", "s"),
        ("_m", "m"),
        ("_c", "°C"),
        ("_pct", "%"),
        ("sigma", "σ"),
        ("sigmas", "σ"),
    ];
    let leaf = key.rsplit('.').next().unwrap_or(key);
    // `pitch_per_accel_deg_s2` is degrees of pitch per m/s² of acceleration
    SUFFIXES.iter().find(|(s, _)| leaf.ends_with(s)).map(|(_, u)| *u)
}

/// What a value shaped like `v` is, in words: "a number", "an array of 3 numbers", …
pub fn shape_of(v: &toml::Value) -> String {
    use toml::Value as V;
    match v {
        V::Float(_) => "a number".into(),
        V::Integer(_) => "an integer".into(),
        V::Boolean(_) => "true or false".into(),
        V::String(_) => "a string".into(),
        V::Datetime(_) => "a date".into(),
        V::Table(_) => "a table".into(),
        V::Array(items) => match items.first() {
            None => "an array".into(),
            Some(first) => {
                let inner = shape_of(first);
                let inner = inner.trim_start_matches("an ").trim_start_matches("a ");
                let plural = if inner.ends_with('s') || inner.ends_with("false") {
                    inner.to_string()
                } else {
                    format!("{inner}s")
                };
                format!("an array of {} {plural}", items.len())
            }
        },
    }
}

/// Whether `v` can stand where `default` does (an integer for a number, arrays of the same
/// length and element shape).
pub fn fits(v: &toml::Value, default: &toml::Value) -> bool {
    use toml::Value as V;
    match (v, default) {
        (V::Float(_) | V::Integer(_), V::Float(_)) => true,
        (V::Integer(_), V::Integer(_)) | (V::Boolean(_), V::Boolean(_)) | (V::String(_), V::String(_)) => true,
        (V::Array(a), V::Array(d)) => a.len() == d.len() && d.first().is_none_or(|d0| a.iter().all(|x| fits(x, d0))),
        (V::Table(_), V::Table(_)) => true,
        _ => false,
    }
}

/// A value as a person wrote it, for messages: `the string "abc"`, `the integer 1`, ….
pub fn describe_value(v: &toml::Value) -> String {
    use toml::Value as V;
    match v {
        V::String(s) => format!("the string {s:?}"),
        V::Integer(i) => format!("the integer {i}"),
        V::Float(x) => format!("the number {x}"),
        V::Boolean(b) => format!("{b}"),
        V::Array(a) => format!("an array of {} element{}", a.len(), if a.len() == 1 { "" } else { "s" }),
        V::Table(_) => "a table".into(),
        V::Datetime(d) => format!("the date {d}"),
    }
}

/// "expected a number in s (default 0.05), got the string \"abc\"" for `key` whose default is
/// `default`.
pub fn expected(key: &str, default: &toml::Value, got: &toml::Value) -> String {
    let unit = unit_of(key).map(|u| format!(" in {u}")).unwrap_or_default();
    format!("expected {}{unit} (default {default}), got {}", shape_of(default), describe_value(got))
}

/// serde's wording of a type error, in the words of the messages above: `invalid type: string
/// "abc", expected u64` → `expected an unsigned integer, got the string "abc"`. Unknown fields
/// and variants get the nearest known name.
pub fn humanize(message: &str) -> String {
    humanize_in(message, "")
}

/// [`humanize`] for a message about the table at `prefix` (an unknown field's name and the
/// suggestion are then given as full keys).
pub fn humanize_in(message: &str, prefix: &str) -> String {
    let full = |name: &str| if prefix.is_empty() { name.to_string() } else { format!("{prefix}.{name}") };
    let words = |t: &str| -> String {
        let t = t.trim();
        let named = match t {
            "u8" | "u16" | "u32" | "u64" | "usize" => "an unsigned integer (0, 1, 2, …)",
            "i8" | "i16" | "i32" | "i64" | "isize" => "an integer",
            "f32" | "f64" => "a number",
            "a boolean" => "true or false",
            "a string" => "a string",
            _ => "",
        };
        if named.is_empty() { t.to_string() } else { named.to_string() }
    };
    if let Some(rest) = message.strip_prefix("invalid type: ")
        && let Some((got, want)) = rest.split_once(", expected ")
    {
        let got = got.trim().replace('`', "");
        return format!("expected {}, got {}", words(want), with_article(&got));
    }
    if let Some(rest) = message.strip_prefix("invalid length ")
        && let Some((got, want)) = rest.split_once(", expected ")
    {
        return format!("expected {}, got {}", words(want), got.trim());
    }
    for what in ["unknown field", "unknown variant"] {
        if let Some(rest) = message.strip_prefix(what) {
            let names: Vec<&str> = rest.split('`').skip(1).step_by(2).collect();
            if let Some((given, known)) = names.split_first() {
                let listed = if known.is_empty() { String::new() } else { format!(" (known: {})", known.join(", ")) };
                let suggestion = nearest(given, known.iter().copied());
                return if what == "unknown field" {
                    format!("unknown key {}{}{listed}", full(given), did_you_mean(suggestion.map(full).as_deref()))
                } else {
                    format!("unknown value {given}{}{listed}", did_you_mean(suggestion))
                };
            }
        }
    }
    message.to_string()
}

fn with_article(got: &str) -> String {
    // serde says `string "abc"`, `integer 1`, `sequence`, `map`
    match got.split_once(' ') {
        Some((kind, value)) if ["string", "integer", "floating", "boolean"].contains(&kind) => {
            format!("the {kind} {value}")
        }
        _ => match got {
            "sequence" => "an array".to_string(),
            "map" => "a table".to_string(),
            other => other.to_string(),
        },
    }
}

/// A value as serde's messages name it (`string "abc"`, ``integer `1` ``): to find, in a
/// table, the leaf a message is about.
fn as_serde_names_it(v: &toml::Value) -> String {
    use toml::Value as V;
    match v {
        V::String(s) => format!("string {s:?}"),
        V::Integer(i) => format!("integer `{i}`"),
        V::Float(x) => format!("floating point `{x}`"),
        V::Boolean(b) => format!("boolean `{b}`"),
        V::Array(_) => "sequence".into(),
        V::Table(_) => "map".into(),
        V::Datetime(d) => format!("{d}"),
    }
}

/// A deserialization error, located: the dotted key it is about and what is wrong, in words.
#[derive(Debug, Clone, PartialEq)]
pub struct Located {
    pub key: String,
    pub message: String,
}

/// Deserialize `value` as `T`; an error names the key it is about. Where serde cannot say
/// (inside an internally tagged enum, whose content it buffers), the key is found from the
/// value the message quotes, or the unknown field it names.
pub fn locate<T: serde::de::DeserializeOwned>(value: toml::Value) -> Result<T, Located> {
    let copy = value.clone();
    serde_path_to_error::deserialize::<_, T>(value).map_err(|e| {
        use serde_path_to_error::Segment;
        let mut parts: Vec<String> = Vec::new();
        for seg in e.path().iter() {
            match seg {
                Segment::Map { key } => parts.push(key.clone()),
                Segment::Seq { index } => parts.push(index.to_string()),
                Segment::Enum { variant } => parts.push(variant.clone()),
                Segment::Unknown => {}
            }
        }
        let message = e.inner().message().to_string();
        let mut node = Some(&copy);
        for p in &parts {
            node = node.and_then(|n| match n {
                toml::Value::Table(t) => t.get(p),
                toml::Value::Array(a) => p.parse::<usize>().ok().and_then(|i| a.get(i)),
                _ => None,
            });
        }
        if let Some(toml::Value::Table(t)) = node {
            // the message is about a leaf of this table: the one it quotes, or the field it names
            let quoted = message.strip_prefix("invalid type: ").and_then(|r| r.split(", expected ").next());
            let unknown = message
                .strip_prefix("unknown field `")
                .and_then(|r| r.split('`').next())
                .filter(|f| !t.is_empty() || !f.is_empty());
            if let Some(q) = quoted
                && let Some((k, _)) = t.iter().find(|(_, v)| as_serde_names_it(v) == q)
            {
                parts.push(k.clone());
            } else if let Some(f) = unknown
                && parts.last().is_none_or(|l| l != f)
            {
                parts.push(f.to_string());
            }
        }
        let key = parts.join(".");
        let table = if message.starts_with("unknown field") {
            parts[..parts.len().saturating_sub(1)].join(".")
        } else {
            String::new()
        };
        Located { message: humanize_in(&message, &table), key }
    })
}

/// The value of `--set KEY=VALUE`, by one rule for every key (navigation or launch profile):
/// a TOML literal (`0.1`, `[0, 0, 1]`, `"a b"`, `true`), else a bare word — no whitespace,
/// quote or `=`, such as `paper` or `/data/drive` — as a string.
pub fn parse_literal(value: &str) -> Result<toml::Value, String> {
    let doc = format!("v = {value}");
    match doc.parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").ok_or_else(|| "no value".to_string()),
        Err(_) if !value.is_empty() && value.chars().all(|c| !c.is_whitespace() && c != '"' && c != '=') => {
            Ok(toml::Value::String(value.to_string()))
        }
        Err(e) => Err(format!("not a TOML value: {}", e.message())),
    }
}

/// The table a dotted key's last part belongs in, made on the way where missing, and that
/// part: where `--set a.b.c=v` writes. An error names the part that is not a table.
pub fn parent_of<'a, 'k>(root: &'a mut toml::Table, key: &'k str) -> Result<(&'a mut toml::Table, &'k str), String> {
    let (path, leaf) = key.rsplit_once('.').map_or(("", key), |(p, l)| (p, l));
    let mut node = root;
    for part in path.split('.').filter(|p| !p.is_empty()) {
        node = node
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| format!("{part} is not a table"))?;
    }
    Ok((node, leaf))
}

/// Every leaf key of a table by dotted path, with its value.
pub fn flatten(table: &toml::Table) -> BTreeMap<String, toml::Value> {
    fn walk(prefix: &str, t: &toml::Table, out: &mut BTreeMap<String, toml::Value>) {
        for (k, v) in t {
            let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
            match v {
                toml::Value::Table(inner) => walk(&key, inner, out),
                other => {
                    out.insert(key, other.clone());
                }
            }
        }
    }
    let mut out = BTreeMap::new();
    walk("", table, &mut out);
    out
}

#[cfg(test)]
mod set_tests {
    use super::*;

    #[test]
    fn a_set_value_is_a_toml_literal_or_a_bare_word() {
        assert_eq!(parse_literal("0.1"), Ok(toml::Value::Float(0.1)));
        assert_eq!(parse_literal("paper"), Ok(toml::Value::String("paper".into())));
        assert_eq!(parse_literal("/data/drive-2"), Ok(toml::Value::String("/data/drive-2".into())));
        assert_eq!(parse_literal("\"a b\""), Ok(toml::Value::String("a b".into())));
        assert!(parse_literal("a b").is_err_and(|e| e.starts_with("not a TOML value")));
        assert!(parse_literal("").is_err());
    }

    #[test]
    fn a_dotted_key_is_written_into_its_table_made_on_the_way() {
        let mut root = toml::Table::new();
        let (t, leaf) = parent_of(&mut root, "a.b.c").unwrap();
        t.insert(leaf.to_string(), toml::Value::Integer(1));
        assert_eq!(root["a"]["b"]["c"], toml::Value::Integer(1));
        let (t, leaf) = parent_of(&mut root, "top").unwrap();
        assert!(t.is_empty() || t.contains_key("a"));
        assert_eq!(leaf, "top");
        assert_eq!(parent_of(&mut root, "a.b.c.d").err().as_deref(), Some("c is not a table"));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_misspelt_key_finds_the_one_meant_and_nonsense_finds_none() {
        let known = ["ekf.correction_delay_s", "ekf.predict_interval_s", "run.name", "gps.lever_arm_m"];
        assert_eq!(nearest("ekf.corection_delay_s", known), Some("ekf.correction_delay_s"));
        assert_eq!(nearest("run.nmae", known), Some("run.name"));
        // the right name in the wrong section
        assert_eq!(nearest("imu.lever_arm_m", known), Some("gps.lever_arm_m"));
        assert_eq!(nearest("colour", known), None);
    }

    #[test]
    fn units_come_from_the_names() {
        assert_eq!(unit_of("ekf.correction_delay_s"), Some("s"));
        assert_eq!(unit_of("gps.lever_arm_m"), Some("m"));
        assert_eq!(unit_of("imu.accel_bias_walk_m_s2_sqrt_s"), Some("m/s²/√s"));
        assert_eq!(unit_of("align.gyro_std_max_deg_s"), Some("°/s"));
        assert_eq!(unit_of("output.decimation"), None);
    }

    #[test]
    fn shapes_and_serde_messages_read_as_words() {
        let three: toml::Value = toml::Value::Array(vec![toml::Value::Float(0.0); 3]);
        assert_eq!(shape_of(&three), "an array of 3 numbers");
        assert!(fits(&toml::Value::Array(vec![toml::Value::Integer(1); 3]), &three));
        assert!(!fits(&toml::Value::Integer(1), &three));
        assert_eq!(
            expected("gps.lever_arm_m", &three, &toml::Value::Integer(1)),
            "expected an array of 3 numbers in m (default [0.0, 0.0, 0.0]), got the integer 1"
        );
        assert_eq!(
            humanize("invalid type: string \"abc\", expected u64"),
            "expected an unsigned integer (0, 1, 2, …), got the string \"abc\""
        );
        assert_eq!(
            humanize("unknown field `nmae`, expected one of `name`, `description`, `date`"),
            "unknown key nmae; did you mean name? (known: name, description, date)"
        );
        assert_eq!(
            humanize("unknown variant `simm`, expected `dataset` or `sim`"),
            "unknown value simm; did you mean sim? (known: dataset, sim)"
        );
    }

    #[test]
    fn keys_are_found_at_their_lines() {
        let text = "[run]\nname = \"x\"\n\n[sources.imu]\nkind = \"sim\"\nseed = 1\n\n[[process]]\nname = \"a\"\n";
        let lines = key_lines(text);
        assert_eq!(lines.get("run.name"), Some(&2));
        assert_eq!(lines.get("sources.imu.seed"), Some(&6));
        assert_eq!(lines.get("process.0.name"), Some(&9));
        assert_eq!(line_in(&lines, "sources.imu.scenario"), line_in(&lines, "sources.imu"));
        assert_eq!(line_in(&lines, "nowhere.at.all"), 0);
    }
}
