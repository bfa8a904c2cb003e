//! The limit flags of a run, defined once: [`Limit`] names each flag, what it applies to
//! ([`Subject`]), its words in reports and recordings, and the unit of an episode's peak;
//! [`LimitMap`] holds one value per flag of one subject (fractions, episodes, longest episodes,
//! per-frame flags), so every summary, check, plot and recording is made by iterating over it.
//!
//! **Adding a flag**: add the variant here (every `match` below then asks for its words), set
//! it where the twin or the run computes it (`run.rs`: the condition and its peak quantity) and
//! document it in `sim/REPORT.md`. Reports, CSV files, recordings and summaries iterate over
//! [`Limit::of`] and pick it up; new columns and keys appear in their outputs.

use std::fmt;
use std::ops::{Index, IndexMut};

use serde::de::{self, MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// What a limit flag is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Subject {
    /// An actuator (a servo and the command it receives).
    Actuator,
    /// A cable (from its pulley to its lip anchor).
    Cable,
}

/// A limit flag: a condition the run evaluates at every physics step (the command clamp: at
/// every frame) for each actuator or cable, and reports as time fractions, episodes and
/// per-frame flags. The definitions are in `sim/REPORT.md` ("Flags").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Limit {
    /// The torque demand exceeds the torque–speed envelope. Peak: |torque demand|, N·m.
    Torque,
    /// The motor turns at or beyond the configured fraction of its no-load speed. Peak: |speed|,
    /// rad/s.
    Speed,
    /// The motor side is against a hard stop. Peak: the penetration beyond the stop, rad.
    Travel,
    /// The retargeting clamped the frame's command to [0, 1]. Peak: |unclamped − clamped|, in
    /// normalised command units.
    CommandClamp,
    /// The cable lost its hold on the anchor (slack beyond its design slack plus
    /// `config.slack_margin_m`). Peak: the slack beyond the design slack, m.
    CableSlack,
    /// The cable's tension exceeds its maximum. Peak: the tension, N.
    CableOverTension,
}

impl Limit {
    /// Every flag, actuator flags first, in report order.
    pub const ALL: [Limit; 6] = [
        Limit::Torque,
        Limit::Speed,
        Limit::Travel,
        Limit::CommandClamp,
        Limit::CableSlack,
        Limit::CableOverTension,
    ];

    /// The flags of `subject`, in report order.
    pub fn of(subject: Subject) -> impl Iterator<Item = Limit> + Clone {
        Limit::ALL
            .into_iter()
            .filter(move |l| l.subject() == subject)
    }

    /// What the flag applies to.
    pub const fn subject(self) -> Subject {
        match self {
            Limit::Torque | Limit::Speed | Limit::Travel | Limit::CommandClamp => Subject::Actuator,
            Limit::CableSlack | Limit::CableOverTension => Subject::Cable,
        }
    }

    /// The key in `sim.json` (`fractions`, `episodes`, `longest`) and the column of the CSV
    /// files: `torque_saturated`, `speed_saturated`, `travel_limit`, `command_clamped`,
    /// `slack`, `over_tension`.
    pub const fn key(self) -> &'static str {
        match self {
            Limit::Torque => "torque_saturated",
            Limit::Speed => "speed_saturated",
            Limit::Travel => "travel_limit",
            Limit::CommandClamp => "command_clamped",
            Limit::CableSlack => "slack",
            Limit::CableOverTension => "over_tension",
        }
    }

    /// The flag whose [`key`](Limit::key) is `key`.
    pub fn from_key(key: &str) -> Option<Limit> {
        Limit::ALL.into_iter().find(|l| l.key() == key)
    }

    /// One word for lists of set flags (the `flags` column of `actuators.csv`): `torque`,
    /// `speed`, `travel`, `clamp`, `slack`, `over_tension`.
    pub const fn tag(self) -> &'static str {
        match self {
            Limit::Torque => "torque",
            Limit::Speed => "speed",
            Limit::Travel => "travel",
            Limit::CommandClamp => "clamp",
            Limit::CableSlack => "slack",
            Limit::CableOverTension => "over_tension",
        }
    }

    /// The flag's name next to its subject's name (`jaw: travel limit 3.2 %`,
    /// `cable upper: slack …`): `torque`, `speed`, `travel limit`, `command clamp`, `slack`,
    /// `over-tension`.
    pub const fn name(self) -> &'static str {
        match self {
            Limit::Torque => "torque",
            Limit::Speed => "speed",
            Limit::Travel => "travel limit",
            Limit::CommandClamp => "command clamp",
            Limit::CableSlack => "slack",
            Limit::CableOverTension => "over-tension",
        }
    }

    /// The words of events, where "limit" follows (`jaw: travel limit 1.2–1.4 s`) and the
    /// subject's kind is not otherwise said: `torque`, `speed`, `travel`, `command clamp`,
    /// `cable slack`, `cable over-tension`. Also the [`Display`](fmt::Display) form.
    pub const fn label(self) -> &'static str {
        match self {
            Limit::Torque => "torque",
            Limit::Speed => "speed",
            Limit::Travel => "travel",
            Limit::CommandClamp => "command clamp",
            Limit::CableSlack => "cable slack",
            Limit::CableOverTension => "cable over-tension",
        }
    }

    /// The unit of an episode's peak for this flag.
    pub const fn peak_unit(self) -> &'static str {
        match self {
            Limit::Torque => "N·m",
            Limit::Speed => "rad/s",
            Limit::Travel => "rad",
            Limit::CommandClamp => "(command units)",
            Limit::CableSlack => "m",
            Limit::CableOverTension => "N",
        }
    }

    /// What the flag means and what its episodes' peak is, in one sentence.
    pub const fn description(self) -> &'static str {
        match self {
            Limit::Torque => {
                "torque demand beyond the torque–speed envelope; peak: |torque demand|, N·m"
            }
            Limit::Speed => {
                "speed at or beyond the configured fraction of no-load speed; peak: |speed|, rad/s"
            }
            Limit::Travel => "against a hard stop; peak: penetration beyond the stop, rad",
            Limit::CommandClamp => {
                "retargeted command clamped to [0, 1] (per frame); peak: |unclamped − clamped|"
            }
            Limit::CableSlack => {
                "slack beyond the design slack plus the slack margin (lost hold on the anchor); \
                 peak: the slack beyond the design slack, m"
            }
            Limit::CableOverTension => "tension above the cable's maximum; peak: tension, N",
        }
    }

    /// True for a flag evaluated once per output frame (the command clamp, a property of the
    /// retargeted trajectory) rather than at every physics step: its fraction is of frames and
    /// its episodes are made of whole frame periods.
    pub const fn per_frame(self) -> bool {
        matches!(self, Limit::CommandClamp)
    }

    /// The slot of this flag in a [`LimitMap`] (its position in [`Limit::ALL`]).
    const fn slot(self) -> usize {
        self as usize
    }
}

impl fmt::Display for Limit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.label())
    }
}

/// One value per limit flag of one [`Subject`]: the flags of an actuator or of a cable.
///
/// Iteration ([`iter`](LimitMap::iter)) and serialisation cover exactly the subject's flags, in
/// report order; serialised it is a map from [`Limit::key`] to the value. Indexing with a flag
/// of the other subject is a programming error: it is caught by a `debug_assert!` and, in a
/// release build, reads the default value the slot was made with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitMap<T> {
    subject: Subject,
    values: [T; Limit::ALL.len()],
}

impl<T: Default> LimitMap<T> {
    /// The map of `subject` with `value(limit)` for each of its flags.
    pub fn from_fn(subject: Subject, mut value: impl FnMut(Limit) -> T) -> Self {
        LimitMap {
            subject,
            values: Limit::ALL.map(|l| {
                if l.subject() == subject {
                    value(l)
                } else {
                    T::default()
                }
            }),
        }
    }

    /// `f(limit, value)` for each flag.
    pub fn map<U: Default>(&self, mut f: impl FnMut(Limit, &T) -> U) -> LimitMap<U> {
        LimitMap::from_fn(self.subject, |l| f(l, &self[l]))
    }
}

impl<T> LimitMap<T> {
    /// What the flags are about.
    pub fn subject(&self) -> Subject {
        self.subject
    }

    /// The subject's flags with their values, in report order.
    pub fn iter(&self) -> impl Iterator<Item = (Limit, &T)> {
        Limit::of(self.subject).map(|l| (l, &self.values[l.slot()]))
    }

    /// The subject's flags with their values, mutable, in report order.
    pub fn iter_mut(&mut self) -> impl Iterator<Item = (Limit, &mut T)> {
        let subject = self.subject;
        Limit::ALL
            .into_iter()
            .zip(self.values.iter_mut())
            .filter(move |(l, _)| l.subject() == subject)
    }
}

impl<T> Index<Limit> for LimitMap<T> {
    type Output = T;

    fn index(&self, limit: Limit) -> &T {
        debug_assert_eq!(limit.subject(), self.subject, "{limit:?} indexed");
        &self.values[limit.slot()]
    }
}

impl<T> IndexMut<Limit> for LimitMap<T> {
    fn index_mut(&mut self, limit: Limit) -> &mut T {
        debug_assert_eq!(limit.subject(), self.subject, "{limit:?} indexed");
        &mut self.values[limit.slot()]
    }
}

impl<T: Serialize> Serialize for LimitMap<T> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(Limit::of(self.subject).count()))?;
        for (limit, value) in self.iter() {
            map.serialize_entry(limit.key(), value)?;
        }
        map.end()
    }
}

/// Every [`Limit::key`], for error messages.
const KEYS: &[&str] = &{
    let mut keys = [""; Limit::ALL.len()];
    let mut i = 0;
    while i < keys.len() {
        keys[i] = Limit::ALL[i].key();
        i += 1;
    }
    keys
};

impl<'de, T: Deserialize<'de> + Default> Deserialize<'de> for LimitMap<T> {
    /// Reads a map with exactly the keys of one subject's flags (in any order).
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct MapVisitor<T>(std::marker::PhantomData<T>);

        impl<'de, T: Deserialize<'de> + Default> Visitor<'de> for MapVisitor<T> {
            type Value = LimitMap<T>;

            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a map from the limit flags of an actuator or a cable to values")
            }

            fn visit_map<A: MapAccess<'de>>(self, mut access: A) -> Result<Self::Value, A::Error> {
                let mut values: [Option<T>; Limit::ALL.len()] = Default::default();
                let mut subject = None;
                while let Some(key) = access.next_key::<String>()? {
                    let limit = Limit::from_key(&key)
                        .ok_or_else(|| de::Error::unknown_field(&key, KEYS))?;
                    if *subject.get_or_insert(limit.subject()) != limit.subject() {
                        return Err(de::Error::custom(format!(
                            "`{key}` is not a flag of the same subject as the other keys"
                        )));
                    }
                    let slot = &mut values[limit.slot()];
                    if slot.is_some() {
                        return Err(de::Error::duplicate_field(limit.key()));
                    }
                    *slot = Some(access.next_value()?);
                }
                let subject = subject.ok_or_else(|| de::Error::invalid_length(0, &self))?;
                if let Some(missing) = Limit::of(subject).find(|l| values[l.slot()].is_none()) {
                    return Err(de::Error::missing_field(missing.key()));
                }
                Ok(LimitMap {
                    subject,
                    values: values.map(Option::unwrap_or_default),
                })
            }
        }

        deserializer.deserialize_map(MapVisitor(std::marker::PhantomData))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_flag_has_one_key_and_belongs_to_one_subject() {
        for (i, l) in Limit::ALL.into_iter().enumerate() {
            assert_eq!(l.slot(), i);
            assert_eq!(Limit::from_key(l.key()), Some(l));
        }
        assert_eq!(
            Limit::of(Subject::Actuator).count() + Limit::of(Subject::Cable).count(),
            Limit::ALL.len()
        );
        assert_eq!(Limit::from_key("torque"), None);
    }

    #[test]
    fn a_map_serialises_its_subjects_flags_in_order_and_reads_back() {
        let m = LimitMap::from_fn(Subject::Cable, |l| l.slot() as f64);
        let json = serde_json::to_string(&m).unwrap();
        assert_eq!(json, r#"{"slack":4.0,"over_tension":5.0}"#);
        assert_eq!(serde_json::from_str::<LimitMap<f64>>(&json).unwrap(), m);
        let a = LimitMap::from_fn(Subject::Actuator, |l| l == Limit::Travel);
        assert_eq!(
            serde_json::to_string(&a).unwrap(),
            r#"{"torque_saturated":false,"speed_saturated":false,"travel_limit":true,"command_clamped":false}"#
        );
        assert_eq!(
            a.iter()
                .filter(|(_, v)| **v)
                .map(|(l, _)| l)
                .collect::<Vec<_>>(),
            [Limit::Travel]
        );
        for bad in [
            r#"{"slack":1.0}"#,
            r#"{"slack":1.0,"torque_saturated":2.0}"#,
            r#"{"slack":1.0,"slack":1.0,"over_tension":2.0}"#,
            r#"{"slak":1.0}"#,
            r#"{}"#,
        ] {
            assert!(serde_json::from_str::<LimitMap<f64>>(bad).is_err(), "{bad}");
        }
    }
}
