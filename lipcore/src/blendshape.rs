//! The blendshape space: the 27 ARKit lip channels (4 `jaw*` and 23 `mouth*`), a pose over them,
//! and the full 61-column layout that Live Link Face writes.
//!
//! Channel values are dimensionless activations in `[0, 1]`, as ARKit defines them.

use std::fmt;

/// Number of lip channels (the 4 `jaw*` and 23 `mouth*` ARKit blendshapes).
pub const CHANNEL_COUNT: usize = 27;

/// One of the 27 ARKit lip blendshapes, in ARKit's documented order.
///
/// The discriminant is the channel's index into a [`Pose`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[allow(missing_docs)] // the variant names are the ARKit names
pub enum Channel {
    JawForward = 0,
    JawLeft,
    JawRight,
    JawOpen,
    MouthClose,
    MouthFunnel,
    MouthPucker,
    MouthLeft,
    MouthRight,
    MouthSmileLeft,
    MouthSmileRight,
    MouthFrownLeft,
    MouthFrownRight,
    MouthDimpleLeft,
    MouthDimpleRight,
    MouthStretchLeft,
    MouthStretchRight,
    MouthRollLower,
    MouthRollUpper,
    MouthShrugLower,
    MouthShrugUpper,
    MouthPressLeft,
    MouthPressRight,
    MouthLowerDownLeft,
    MouthLowerDownRight,
    MouthUpperUpLeft,
    MouthUpperUpRight,
}

impl Channel {
    /// All 27 channels in index order.
    pub const ALL: [Channel; CHANNEL_COUNT] = [
        Channel::JawForward,
        Channel::JawLeft,
        Channel::JawRight,
        Channel::JawOpen,
        Channel::MouthClose,
        Channel::MouthFunnel,
        Channel::MouthPucker,
        Channel::MouthLeft,
        Channel::MouthRight,
        Channel::MouthSmileLeft,
        Channel::MouthSmileRight,
        Channel::MouthFrownLeft,
        Channel::MouthFrownRight,
        Channel::MouthDimpleLeft,
        Channel::MouthDimpleRight,
        Channel::MouthStretchLeft,
        Channel::MouthStretchRight,
        Channel::MouthRollLower,
        Channel::MouthRollUpper,
        Channel::MouthShrugLower,
        Channel::MouthShrugUpper,
        Channel::MouthPressLeft,
        Channel::MouthPressRight,
        Channel::MouthLowerDownLeft,
        Channel::MouthLowerDownRight,
        Channel::MouthUpperUpLeft,
        Channel::MouthUpperUpRight,
    ];

    /// The channel's index into a [`Pose`] (`0..27`).
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The channel at `index`, if `index < 27`.
    pub fn from_index(index: usize) -> Option<Channel> {
        Channel::ALL.get(index).copied()
    }

    /// The ARKit name, camelCase (`jawOpen`).
    pub const fn arkit_name(self) -> &'static str {
        match self {
            Channel::JawForward => "jawForward",
            Channel::JawLeft => "jawLeft",
            Channel::JawRight => "jawRight",
            Channel::JawOpen => "jawOpen",
            Channel::MouthClose => "mouthClose",
            Channel::MouthFunnel => "mouthFunnel",
            Channel::MouthPucker => "mouthPucker",
            Channel::MouthLeft => "mouthLeft",
            Channel::MouthRight => "mouthRight",
            Channel::MouthSmileLeft => "mouthSmileLeft",
            Channel::MouthSmileRight => "mouthSmileRight",
            Channel::MouthFrownLeft => "mouthFrownLeft",
            Channel::MouthFrownRight => "mouthFrownRight",
            Channel::MouthDimpleLeft => "mouthDimpleLeft",
            Channel::MouthDimpleRight => "mouthDimpleRight",
            Channel::MouthStretchLeft => "mouthStretchLeft",
            Channel::MouthStretchRight => "mouthStretchRight",
            Channel::MouthRollLower => "mouthRollLower",
            Channel::MouthRollUpper => "mouthRollUpper",
            Channel::MouthShrugLower => "mouthShrugLower",
            Channel::MouthShrugUpper => "mouthShrugUpper",
            Channel::MouthPressLeft => "mouthPressLeft",
            Channel::MouthPressRight => "mouthPressRight",
            Channel::MouthLowerDownLeft => "mouthLowerDownLeft",
            Channel::MouthLowerDownRight => "mouthLowerDownRight",
            Channel::MouthUpperUpLeft => "mouthUpperUpLeft",
            Channel::MouthUpperUpRight => "mouthUpperUpRight",
        }
    }

    /// The Live Link Face column name, PascalCase (`JawOpen`).
    pub fn live_link_name(self) -> String {
        let name = self.arkit_name();
        let mut out = String::with_capacity(name.len());
        let mut chars = name.chars();
        if let Some(first) = chars.next() {
            out.push(first.to_ascii_uppercase());
        }
        out.extend(chars);
        out
    }

    /// Parses a channel name in ARKit camelCase (`jawOpen`) or Live Link Face PascalCase
    /// (`JawOpen`). Other capitalisations are rejected, so a typo is not silently accepted.
    pub fn from_name(name: &str) -> Option<Channel> {
        // The ARKit names are ASCII: bytes compare as characters (a header of 61 columns is
        // looked up in every viseme file of the library at every start).
        let n = name.as_bytes();
        Channel::ALL.into_iter().find(|channel| {
            let a = channel.arkit_name().as_bytes();
            n.len() == a.len()
                && match (n.split_first(), a.split_first()) {
                    (Some((nf, nr)), Some((af, ar))) => {
                        (nf == af || *nf == af.to_ascii_uppercase()) && nr == ar
                    }
                    _ => false,
                }
        })
    }

    /// True for the four `jaw*` channels.
    pub const fn is_jaw(self) -> bool {
        (self as usize) < 4
    }
}

/// Serialised as the ARKit camelCase name (`"jawOpen"`).
impl serde::Serialize for Channel {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.arkit_name())
    }
}

/// Read from the ARKit camelCase or the Live Link Face PascalCase name.
impl<'de> serde::Deserialize<'de> for Channel {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let name = String::deserialize(deserializer)?;
        Channel::from_name(&name).ok_or_else(|| {
            serde::de::Error::custom(format!("`{name}` is not an ARKit lip channel"))
        })
    }
}

impl fmt::Display for Channel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.arkit_name())
    }
}

/// Activations of the 27 lip channels at one instant, indexed by [`Channel::index`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose(pub [f64; CHANNEL_COUNT]);

impl Pose {
    /// All channels at zero.
    pub const ZERO: Pose = Pose([0.0; CHANNEL_COUNT]);

    /// The value of one channel.
    pub fn get(&self, channel: Channel) -> f64 {
        self.0[channel.index()]
    }

    /// Sets the value of one channel.
    pub fn set(&mut self, channel: Channel, value: f64) {
        self.0[channel.index()] = value;
    }

    /// `(1 − w)·self + w·other`, channel by channel.
    pub fn lerp(&self, other: &Pose, w: f64) -> Pose {
        let mut out = [0.0; CHANNEL_COUNT];
        for ((o, a), b) in out.iter_mut().zip(self.0.iter()).zip(other.0.iter()) {
            *o = (1.0 - w) * a + w * b;
        }
        Pose(out)
    }

    /// Every channel clamped to `[0, 1]`.
    pub fn clamped(&self) -> Pose {
        Pose(self.0.map(|v| v.clamp(0.0, 1.0)))
    }

    /// Iterates `(channel, value)` in channel order.
    pub fn iter(&self) -> impl Iterator<Item = (Channel, f64)> + '_ {
        Channel::ALL.into_iter().zip(self.0.iter().copied())
    }
}

impl Default for Pose {
    fn default() -> Self {
        Pose::ZERO
    }
}

/// The value columns of a Live Link Face CSV in the app's order (61 columns: 52 ARKit blendshapes,
/// then head and eye rotations). A Live Link Face CSV starts with `Timecode,BlendshapeCount`
/// followed by these.
pub const LIVE_LINK_COLUMNS: [&str; 61] = [
    "EyeBlinkLeft",
    "EyeLookDownLeft",
    "EyeLookInLeft",
    "EyeLookOutLeft",
    "EyeLookUpLeft",
    "EyeSquintLeft",
    "EyeWideLeft",
    "EyeBlinkRight",
    "EyeLookDownRight",
    "EyeLookInRight",
    "EyeLookOutRight",
    "EyeLookUpRight",
    "EyeSquintRight",
    "EyeWideRight",
    "JawForward",
    "JawRight",
    "JawLeft",
    "JawOpen",
    "MouthClose",
    "MouthFunnel",
    "MouthPucker",
    "MouthRight",
    "MouthLeft",
    "MouthSmileLeft",
    "MouthSmileRight",
    "MouthFrownLeft",
    "MouthFrownRight",
    "MouthDimpleLeft",
    "MouthDimpleRight",
    "MouthStretchLeft",
    "MouthStretchRight",
    "MouthRollLower",
    "MouthRollUpper",
    "MouthShrugLower",
    "MouthShrugUpper",
    "MouthPressLeft",
    "MouthPressRight",
    "MouthLowerDownLeft",
    "MouthLowerDownRight",
    "MouthUpperUpLeft",
    "MouthUpperUpRight",
    "BrowDownLeft",
    "BrowDownRight",
    "BrowInnerUp",
    "BrowOuterUpLeft",
    "BrowOuterUpRight",
    "CheekPuff",
    "CheekSquintLeft",
    "CheekSquintRight",
    "NoseSneerLeft",
    "NoseSneerRight",
    "TongueOut",
    "HeadYaw",
    "HeadPitch",
    "HeadRoll",
    "LeftEyeYaw",
    "LeftEyePitch",
    "LeftEyeRoll",
    "RightEyeYaw",
    "RightEyePitch",
    "RightEyeRoll",
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_in_both_spellings() {
        for channel in Channel::ALL {
            assert_eq!(Channel::from_name(channel.arkit_name()), Some(channel));
            assert_eq!(Channel::from_name(&channel.live_link_name()), Some(channel));
            assert_eq!(Channel::from_index(channel.index()), Some(channel));
        }
        assert_eq!(Channel::from_name("JawOpen"), Some(Channel::JawOpen));
        assert_eq!(Channel::from_name("jawopen"), None);
        assert_eq!(Channel::from_name("JAWOPEN"), None);
        assert_eq!(Channel::from_name(""), None);
        assert_eq!(Channel::from_name("EyeBlinkLeft"), None);
        assert_eq!(Channel::from_name("ʲawOpen"), None);
        assert_eq!(Channel::from_name("jawOpe"), None);
    }

    #[test]
    fn every_lip_channel_is_a_live_link_column() {
        for channel in Channel::ALL {
            let name = channel.live_link_name();
            assert!(LIVE_LINK_COLUMNS.contains(&name.as_str()), "{name}");
        }
        let lip_columns = LIVE_LINK_COLUMNS
            .iter()
            .filter(|c| Channel::from_name(c).is_some())
            .count();
        assert_eq!(lip_columns, CHANNEL_COUNT);
    }

    #[test]
    fn jaw_channels_are_the_first_four() {
        let jaws: Vec<_> = Channel::ALL.into_iter().filter(|c| c.is_jaw()).collect();
        assert_eq!(
            jaws,
            [
                Channel::JawForward,
                Channel::JawLeft,
                Channel::JawRight,
                Channel::JawOpen
            ]
        );
    }
}
