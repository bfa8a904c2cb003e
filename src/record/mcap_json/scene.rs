//! The `/mouth` messages written straight into the message buffer: byte for byte the JSON that
//! serde_json writes for the [`super::SceneUpdate`] of the same frame (the test below checks it
//! against that reference), at about a third of its cost. The mouth is most of `run.mcap`'s
//! JSON, and its writer was the longest thread of a run's outputs.
//!
//! Numbers go through serde_json's own formatter (shortest round-trip digits, `null` for a
//! non-finite value, as its serializer writes them), strings through its escaper; the parts
//! that are the same in every frame (orientations, sizes, colours, empty lists) are written as
//! constant text.

use serde_json::ser::{CompactFormatter, Formatter as _};

use super::{
    ANCHOR_DIAMETER_M, CABLE_THICKNESS_M, Color, FoxPose, JAW_THICKNESS_M, LINE_LIST, LINE_STRIP,
    LINKAGE_THICKNESS_M, LIP_THICKNESS_M, Stamp, Vec3,
};
use crate::record::colors::{self, Rgba};
use crate::record::{MouthAnimation, MouthFrame, Point3, SKULL_FRAME_ID};

/// The JSON of one `foxglove.SceneUpdate` being written into a buffer.
struct Json<'b>(&'b mut Vec<u8>);

impl Json<'_> {
    fn raw(&mut self, text: &str) {
        self.0.extend_from_slice(text.as_bytes());
    }

    fn f64(&mut self, v: f64) {
        if v.is_finite() {
            // Writing into a `Vec` cannot fail.
            let _ = CompactFormatter.write_f64(self.0, v);
        } else {
            self.raw("null");
        }
    }

    fn f32(&mut self, v: f32) {
        if v.is_finite() {
            let _ = CompactFormatter.write_f32(self.0, v);
        } else {
            self.raw("null");
        }
    }

    fn u32(&mut self, v: u32) {
        let _ = CompactFormatter.write_u32(self.0, v);
    }

    fn str(&mut self, s: &str) {
        // A `&str` always serialises.
        let _ = serde_json::to_writer(&mut *self.0, s);
    }

    fn stamp(&mut self, t: Stamp) {
        self.raw("{\"sec\":");
        self.u32(t.sec);
        self.raw(",\"nsec\":");
        self.u32(t.nsec);
        self.raw("}");
    }

    fn vec3(&mut self, v: Vec3) {
        self.raw("{\"x\":");
        self.f64(v.x);
        self.raw(",\"y\":");
        self.f64(v.y);
        self.raw(",\"z\":");
        self.f64(v.z);
        self.raw("}");
    }

    fn color(&mut self, c: Color) {
        self.raw("{\"r\":");
        self.f64(c.r);
        self.raw(",\"g\":");
        self.f64(c.g);
        self.raw(",\"b\":");
        self.f64(c.b);
        self.raw(",\"a\":");
        self.f64(c.a);
        self.raw("}");
    }

    fn pose(&mut self, p: FoxPose) {
        self.raw("{\"position\":");
        self.vec3(p.position);
        let q = p.orientation;
        self.raw(",\"orientation\":{\"x\":");
        self.f32(q.x);
        self.raw(",\"y\":");
        self.f32(q.y);
        self.raw(",\"z\":");
        self.f32(q.z);
        self.raw(",\"w\":");
        self.f32(q.w);
        self.raw("}}");
    }

    /// A `foxglove.LinePrimitive`; `colors` empty or one per point.
    fn line(
        &mut self,
        kind: u8,
        pose: FoxPose,
        thickness: f64,
        points: impl Iterator<Item = Point3>,
        color: Color,
        colors: &[Color],
    ) {
        self.raw("{\"type\":");
        self.u32(u32::from(kind));
        self.raw(",\"pose\":");
        self.pose(pose);
        self.raw(",\"thickness\":");
        self.f64(thickness);
        self.raw(",\"scale_invariant\":false,\"points\":[");
        for (i, p) in points.enumerate() {
            if i > 0 {
                self.raw(",");
            }
            self.vec3(p.into());
        }
        self.raw("],\"color\":");
        self.color(color);
        self.raw(",\"colors\":[");
        for (i, c) in colors.iter().enumerate() {
            if i > 0 {
                self.raw(",");
            }
            self.color(*c);
        }
        self.raw("],\"indices\":[]}");
    }

    fn strip(&mut self, points: impl Iterator<Item = Point3>, thickness: f64, color: Rgba) {
        let identity = FoxPose::IDENTITY;
        self.line(LINE_STRIP, identity, thickness, points, color.into(), &[]);
    }
}

/// Appends the `/mouth` message of `frame` to `buf`: what `serde_json::to_writer` writes for
/// `super::scene_update(mouth, frame)` (see there what the scene holds).
pub(super) fn encode(mouth: &MouthAnimation<'_>, frame: &MouthFrame, buf: &mut Vec<u8>) {
    let mut j = Json(buf);
    j.raw("{\"deletions\":[],\"entities\":[{\"timestamp\":");
    j.stamp(Stamp::at(frame.time_s));
    j.raw(",\"frame_id\":");
    j.str(SKULL_FRAME_ID);
    j.raw(",\"id\":");
    j.str("mouth");
    j.raw(",\"lifetime\":");
    j.stamp(Stamp { sec: 0, nsec: 0 });
    j.raw(",\"frame_locked\":true,\"metadata\":[],\"arrows\":[],\"cubes\":[],\"spheres\":[");
    let d = ANCHOR_DIAMETER_M;
    let anchor = Color::from(colors::ANCHOR);
    for (i, &p) in frame.anchors_m.iter().enumerate() {
        if i > 0 {
            j.raw(",");
        }
        j.raw("{\"pose\":");
        j.pose(FoxPose::at(p));
        j.raw(",\"size\":");
        j.vec3(Vec3 { x: d, y: d, z: d });
        j.raw(",\"color\":");
        j.color(anchor);
        j.raw("}");
    }
    j.raw("],\"cylinders\":[],\"lines\":[");
    j.line(
        LINE_STRIP,
        FoxPose::of(frame.world_from_jaw),
        JAW_THICKNESS_M,
        mouth.jaw_outline_m.iter().copied(),
        colors::JAW.into(),
        &[],
    );
    let anchor_at = |i: &usize| frame.anchors_m.get(*i).copied().unwrap_or([f32::NAN; 3]);
    j.raw(",");
    j.strip(
        mouth.upper_contour.iter().map(anchor_at),
        LIP_THICKNESS_M,
        colors::LIPS,
    );
    j.raw(",");
    j.strip(
        mouth.lower_contour.iter().map(anchor_at),
        LIP_THICKNESS_M,
        colors::LIPS,
    );
    let mut cable_colors = Vec::with_capacity(2 * frame.cables.len());
    for (c, info) in frame.cables.iter().zip(&mouth.cables) {
        let color: Color = colors::cable(c.tension_n, info.max_tension_n, c.slack).into();
        cable_colors.extend([color, color]);
    }
    let cable_points = frame
        .cables
        .iter()
        .zip(&mouth.cables)
        .flat_map(|(c, info)| [c.routing_m, mouth.cable_anchor(frame, info)]);
    j.raw(",");
    j.line(
        LINE_LIST,
        FoxPose::IDENTITY,
        CABLE_THICKNESS_M,
        cable_points,
        colors::CABLE_SLACK.into(),
        &cable_colors,
    );
    if let Some(l) = frame.four_bar {
        j.raw(",");
        j.strip(
            [l.horn_pivot_m, l.horn_tip_m, l.rod_jaw_end_m, l.jaw_hinge_m].into_iter(),
            LINKAGE_THICKNESS_M,
            colors::LINKAGE,
        );
    }
    j.raw("],\"triangles\":[],\"texts\":[],\"models\":[]}]}");
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::{CableInfo, CableState, FourBar, RigidTransform, RoutingBody};

    fn mouth(cables: usize) -> MouthAnimation<'static> {
        MouthAnimation {
            skull_outline_m: vec![[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]],
            jaw_outline_m: vec![
                [-0.075, 0.05, 0.025],
                [-0.004, 0.0, -0.046],
                [1e-7, -0.0, 3.5],
            ],
            anchor_names: (0..5).map(|i| format!("a{i}")).collect(),
            upper_contour: vec![0, 1, 2],
            lower_contour: vec![0, 3, 4, 9],
            cables: (0..cables)
                .map(|i| CableInfo {
                    name: format!("c\"{i}\\"),
                    max_tension_n: 10.0,
                    anchor: i % 5,
                    routing_body: RoutingBody::Skull,
                    routing_point_m: [0.01, 0.02, 0.03],
                })
                .collect(),
            frames: Vec::new(),
            made: None,
        }
    }

    fn frame(seed: u32, cables: usize, four_bar: bool) -> MouthFrame {
        // Awkward numbers: negative zero, NaN, infinities, subnormals, values that round to
        // ties at 10 µm, large and tiny magnitudes.
        let odd = [
            -0.0,
            f32::NAN,
            f32::INFINITY,
            1e-40,
            0.000_005,
            -0.060_799_997,
            123.456,
            -1e-12,
            0.012_345_678,
        ];
        let mut k = seed as usize;
        let mut next = || {
            k = k.wrapping_mul(2_654_435_761).wrapping_add(7);
            let v = odd[k % odd.len()];
            if k.is_multiple_of(3) {
                v
            } else {
                (k % 1000) as f32 * 1.3e-5 - 0.006
            }
        };
        let mut p = || [next(), next(), next()];
        MouthFrame {
            time_s: f64::from(seed) * 0.016_666_666_7,
            world_from_jaw: RigidTransform {
                translation_m: p(),
                rotation_xyzw: [0.0, 0.027_147_703, -0.0, 0.999_631_4],
            },
            anchors_m: (0..5).map(|_| p()).collect(),
            cables: (0..cables)
                .map(|i| CableState {
                    routing_m: p(),
                    tension_n: [0.0, 3.0, 12.0, f32::NAN][i % 4],
                    slack: i.is_multiple_of(3),
                })
                .collect(),
            four_bar: four_bar.then(|| FourBar {
                horn_pivot_m: p(),
                horn_tip_m: p(),
                rod_jaw_end_m: p(),
                jaw_hinge_m: p(),
            }),
        }
    }

    #[test]
    fn writes_what_serde_json_writes_for_the_scene() {
        for seed in 0..200 {
            for (cables, four_bar) in [(0, false), (1, true), (7, true), (3, false)] {
                let m = mouth(cables);
                let f = frame(seed, cables, four_bar);
                let reference =
                    serde_json::to_vec(&super::super::scene_update(&m, &f)).unwrap_or_default();
                let mut fast = Vec::new();
                encode(&m, &f, &mut fast);
                assert!(
                    fast == reference,
                    "seed {seed}, {cables} cables:\n{}\n{}",
                    String::from_utf8_lossy(&fast),
                    String::from_utf8_lossy(&reference)
                );
            }
        }
    }
}
