//! Key checking before deserialisation: unknown fields, wrong units and typos get errors that
//! name the field path and the field the format expects.
//!
//! The allowed keys of each table are read from the serde derive itself (a derived
//! `Deserialize` passes its field list to `Deserializer::deserialize_struct`), so the list
//! cannot drift from the structs in [`super::raw`].

use std::fmt;

use lipcore::blendshape::Channel;
use serde::de::{self, Deserialize, Deserializer, Visitor};

use super::error::ModelError;
use super::raw;

/// Unit suffixes of the format, longest first, with the unit in words.
const UNITS: [(&str, &str); 14] = [
    ("_nm_s_per_rad", "N·m·s/rad"),
    ("_nm_per_rad_s", "N·m/(rad·s)"),
    ("_nm_per_rad", "N·m/rad"),
    ("_n_s_per_m", "N·s/m"),
    ("_n_per_m", "N/m"),
    ("_kg_m2", "kg·m²"),
    ("_rad_s", "rad/s"),
    ("_kg", "kg"),
    ("_nm", "N·m"),
    ("_rad", "rad"),
    ("_hz", "Hz"),
    ("_m", "m"),
    ("_n", "N"),
    ("_s", "s"),
];

/// The field names a derived `Deserialize` struct accepts.
pub(crate) fn fields_of<T: for<'de> Deserialize<'de>>() -> &'static [&'static str] {
    let mut fields: &'static [&'static str] = &[];
    let _ = T::deserialize(FieldsProbe { out: &mut fields });
    fields
}

/// Checks the keys of the whole model table; the first problem is returned.
pub(crate) fn check_model(source: &str, table: &toml::Table) -> Result<(), ModelError> {
    check_table::<raw::RawModel>(source, "", table)?;
    if let Some(skull) = table.get("skull").and_then(toml::Value::as_table) {
        check_table::<raw::RawSkull>(source, "skull", skull)?;
        check_array::<raw::RawLandmark>(source, "skull.landmarks", skull.get("landmarks"))?;
    }
    if let Some(jaw) = table.get("jaw").and_then(toml::Value::as_table) {
        check_table::<raw::RawJaw>(source, "jaw", jaw)?;
        if let Some(fb) = jaw.get("four_bar").and_then(toml::Value::as_table) {
            check_table::<raw::RawFourBar>(source, "jaw.four_bar", fb)?;
        }
    }
    check_array::<raw::RawAnchor>(source, "anchors", table.get("anchors"))?;
    if let Some(contours) = table.get("contours").and_then(toml::Value::as_table) {
        check_table::<raw::RawContours>(source, "contours", contours)?;
        for name in ["upper", "lower"] {
            if let Some(c) = contours.get(name).and_then(toml::Value::as_table) {
                check_table::<raw::RawContour>(source, &format!("contours.{name}"), c)?;
            }
        }
    }
    check_array::<raw::RawCable>(source, "cables", table.get("cables"))?;
    check_array::<raw::RawActuator>(source, "actuators", table.get("actuators"))?;
    if let Some(rt) = table.get("retargeting").and_then(toml::Value::as_table) {
        check_table::<raw::RawRetargeting>(source, "retargeting", rt)?;
        check_array::<raw::RawRow>(source, "retargeting.rows", rt.get("rows"))?;
        check_array::<raw::RawCorrection>(
            source,
            "retargeting.corrections",
            rt.get("corrections"),
        )?;
        if let Some(rows) = rt.get("rows").and_then(toml::Value::as_array) {
            for (i, row) in rows.iter().enumerate() {
                if let Some(weights) = row.get("weights").and_then(toml::Value::as_table) {
                    check_channels(source, &format!("retargeting.rows[{i}].weights"), weights)?;
                }
            }
        }
    }
    Ok(())
}

fn check_array<T: for<'de> Deserialize<'de>>(
    source: &str,
    path: &str,
    value: Option<&toml::Value>,
) -> Result<(), ModelError> {
    let Some(items) = value.and_then(toml::Value::as_array) else {
        return Ok(());
    };
    for (i, item) in items.iter().enumerate() {
        if let Some(t) = item.as_table() {
            check_table::<T>(source, &format!("{path}[{i}]"), t)?;
        }
    }
    Ok(())
}

fn check_table<T: for<'de> Deserialize<'de>>(
    source: &str,
    path: &str,
    table: &toml::Table,
) -> Result<(), ModelError> {
    let fields = fields_of::<T>();
    for key in table.keys() {
        if !fields.contains(&key.as_str()) {
            return Err(unknown_key(source, path, key, fields));
        }
    }
    Ok(())
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

/// The error for `key`, which is not one of `fields`: a wrong or missing unit when a field of
/// the same quantity exists, else a typo with the nearest field, else the list of fields.
pub(crate) fn unknown_key(source: &str, path: &str, key: &str, fields: &[&str]) -> ModelError {
    for field in fields {
        let Some((stem, unit)) = split_unit(field) else {
            continue;
        };
        let same_quantity = key == stem
            || key
                .strip_prefix(stem)
                .and_then(|rest| rest.strip_prefix('_'))
                .is_some_and(|unit| !unit.is_empty());
        if same_quantity {
            return ModelError::WrongUnit {
                source_name: source.to_string(),
                path: join(path, key),
                found: key.to_string(),
                expected: field.to_string(),
                unit: unit.to_string(),
            };
        }
    }
    let nearest = fields
        .iter()
        .map(|f| (edit_distance(key, f), *f))
        .filter(|(d, f)| *d <= 3.max(f.len() / 4))
        .min();
    let hint = match nearest {
        Some((_, f)) => format!("; did you mean `{f}`?"),
        None => format!("; fields here are: {}", fields.join(", ")),
    };
    ModelError::UnknownField {
        source_name: source.to_string(),
        path: join(path, key),
        found: key.to_string(),
        hint,
    }
}

/// `(stem, unit in words)` of a field that ends in a unit suffix.
fn split_unit(field: &str) -> Option<(&str, &'static str)> {
    UNITS.iter().find_map(|(suffix, words)| {
        field
            .strip_suffix(suffix)
            .filter(|stem| !stem.is_empty())
            .map(|stem| (stem, *words))
    })
}

fn check_channels(source: &str, path: &str, table: &toml::Table) -> Result<(), ModelError> {
    let names: Vec<&str> = Channel::ALL.iter().map(|c| c.arkit_name()).collect();
    for key in table.keys() {
        if Channel::from_name(key).is_none() {
            let nearest = names
                .iter()
                .map(|n| {
                    (
                        edit_distance(&key.to_ascii_lowercase(), &n.to_ascii_lowercase()),
                        *n,
                    )
                })
                .min();
            let hint = match nearest {
                Some((d, n)) if d <= 3 => format!("did you mean `{n}`?"),
                _ => "the 27 ARKit lip channels are jaw* and mouth* (e.g. `jawOpen`)".to_string(),
            };
            return Err(ModelError::Invalid {
                source_name: source.to_string(),
                path: join(path, key),
                message: format!("`{key}` is not an ARKit lip blendshape; {hint}"),
            });
        }
    }
    Ok(())
}

/// Levenshtein distance (small strings only).
pub(crate) fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        if let Some(c0) = cur.first_mut() {
            *c0 = i + 1;
        }
        for (j, cb) in b.iter().enumerate() {
            let substitution = prev.get(j).copied().unwrap_or(0) + usize::from(ca != *cb);
            let deletion = prev.get(j + 1).copied().unwrap_or(0) + 1;
            let insertion = cur.get(j).copied().unwrap_or(0) + 1;
            if let Some(slot) = cur.get_mut(j + 1) {
                *slot = substitution.min(deletion).min(insertion);
            }
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev.last().copied().unwrap_or(0)
}

/// A deserialiser that records the field list a derived struct asks for, then stops.
struct FieldsProbe<'a> {
    out: &'a mut &'static [&'static str],
}

#[derive(Debug)]
struct Stop;

impl fmt::Display for Stop {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("field probe")
    }
}

impl std::error::Error for Stop {}

impl de::Error for Stop {
    fn custom<T: fmt::Display>(_msg: T) -> Self {
        Stop
    }
}

impl<'de> Deserializer<'de> for FieldsProbe<'_> {
    type Error = Stop;

    fn deserialize_any<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, Stop> {
        Err(Stop)
    }

    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        _visitor: V,
    ) -> Result<V::Value, Stop> {
        *self.out = fields;
        Err(Stop)
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier
        ignored_any
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_come_from_the_derive() {
        let fields = fields_of::<raw::RawActuator>();
        assert!(fields.contains(&"stall_torque_nm"));
        assert!(fields.contains(&"backlash_rad"));
        assert!(fields_of::<raw::RawModel>().contains(&"retargeting"));
    }

    fn check(key: &str, expected: &str) {
        let err = unknown_key(
            "f.toml",
            "actuators[3]",
            key,
            fields_of::<raw::RawActuator>(),
        );
        assert_eq!(err.to_string(), expected);
    }

    #[test]
    fn unknown_keys_get_unit_and_typo_hints() {
        check(
            "stall_torque_kgcm",
            "f.toml: actuators[3].stall_torque_kgcm: wrong unit: this format has no field \
             `stall_torque_kgcm`; give the value as `stall_torque_nm` (in N·m)",
        );
        check(
            "no_load_speed_rpm",
            "f.toml: actuators[3].no_load_speed_rpm: wrong unit: this format has no field \
             `no_load_speed_rpm`; give the value as `no_load_speed_rad_s` (in rad/s)",
        );
        check(
            "latency",
            "f.toml: actuators[3].latency: wrong unit: this format has no field `latency`; give \
             the value as `latency_s` (in s)",
        );
        check(
            "stall_torqe_nm",
            "f.toml: actuators[3].stall_torqe_nm: unknown field `stall_torqe_nm`; did you mean \
             `stall_torque_nm`?",
        );
        let err = unknown_key("f.toml", "jaw", "mass_g", fields_of::<raw::RawJaw>());
        assert!(
            err.to_string()
                .contains("give the value as `mass_kg` (in kg)"),
            "{err}"
        );
    }

    #[test]
    fn edit_distance_counts_edits() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("same", "same"), 0);
    }
}
