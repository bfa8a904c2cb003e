//! The virtual face capture (`sim::capture`) tested the way a camera is: poses with a known
//! answer, held on the twin, and mirror symmetry.

mod common;

use lipcore::blendshape::{Channel, Pose};
use sim::capture::VirtualCapture;
use sim::geometry::MouthGeometry;
use sim::model::HeadModel;

/// `pose` retargeted by the model's own map and held on the twin (ramped in over 0.3 s,
/// settled 1.5 s): the mouth's geometry.
fn hold(model: &HeadModel, pose: &Pose) -> MouthGeometry {
    sim::design::hold(model, pose, 1.5, 0.3).unwrap().geometry()
}

fn pose(values: &[(Channel, f64)]) -> Pose {
    let mut p = Pose::default();
    for (c, v) in values {
        p.set(*c, *v);
    }
    p
}

fn show(label: &str, p: &Pose) -> String {
    let parts: Vec<String> = Channel::ALL
        .iter()
        .filter(|c| p.get(**c) >= 0.02)
        .map(|c| format!("{} {:.3}", c.arkit_name(), p.get(*c)))
        .collect();
    format!("{label}: {}", parts.join(", "))
}

fn camera() -> (HeadModel, VirtualCapture) {
    let model = common::head14();
    let camera = VirtualCapture::of(&model).unwrap();
    (model, camera)
}

/// Every channel the camera read above `floor`, but `except`.
fn others(p: &Pose, except: &[Channel], floor: f64) -> Vec<String> {
    Channel::ALL
        .iter()
        .filter(|c| !except.contains(c) && p.get(**c) > floor)
        .map(|c| format!("{} {:.3}", c.arkit_name(), p.get(*c)))
        .collect()
}

#[test]
fn the_jaw_alone_at_known_angles_reads_jaw_open_alone() {
    let (model, camera) = camera();
    assert!(
        (camera.jaw_full_rad() - 0.35).abs() < 0.01,
        "{}",
        camera.jaw_full_rad()
    );
    for v in [0.1, 0.25, 0.5, 0.75, 1.0] {
        let seen = camera.capture(&hold(&model, &pose(&[(Channel::JawOpen, v)])));
        println!("{}", show(&format!("jawOpen {v}"), &seen));
        let jaw = seen.get(Channel::JawOpen);
        assert!((jaw - v).abs() <= 0.05, "jawOpen {v} read as {jaw}");
        let rest = others(&seen, &[Channel::JawOpen], 0.05);
        assert!(rest.is_empty(), "jawOpen {v} also read {rest:?}");
    }
}

#[test]
fn corners_pulled_symmetrically_read_as_a_smile_not_a_stretch() {
    let (model, camera) = camera();
    for v in [0.3, 0.6] {
        let asked = pose(&[(Channel::MouthSmileLeft, v), (Channel::MouthSmileRight, v)]);
        let seen = camera.capture(&hold(&model, &asked));
        println!("{}", show(&format!("smile {v}"), &seen));
        for (smile, stretch) in [
            (Channel::MouthSmileLeft, Channel::MouthStretchLeft),
            (Channel::MouthSmileRight, Channel::MouthStretchRight),
        ] {
            let (s, t) = (seen.get(smile), seen.get(stretch));
            assert!(
                (s - v).abs() <= 0.05 * v.max(1.0) + 0.05,
                "smile {v} read as {s}"
            );
            assert!(t <= 0.05, "smile {v} read as stretch {t}");
        }
        assert!(seen.get(Channel::JawOpen) <= 0.05);
    }
}

/// The mirror image of a pose: left and right channels swapped, mouthLeft ↔ mouthRight.
fn mirrored(p: &Pose) -> Pose {
    let mut m = Pose::default();
    for c in Channel::ALL {
        let name = c.arkit_name();
        let swapped = if let Some(stem) = name.strip_suffix("Left") {
            format!("{stem}Right")
        } else if let Some(stem) = name.strip_suffix("Right") {
            format!("{stem}Left")
        } else {
            name.to_string()
        };
        m.set(Channel::from_name(&swapped).unwrap(), p.get(c));
    }
    m
}

#[test]
fn a_pose_and_its_mirror_image_read_as_mirror_images() {
    let (model, camera) = camera();
    let asked = pose(&[
        (Channel::JawOpen, 0.3),
        (Channel::MouthSmileLeft, 0.5),
        (Channel::MouthUpperUpLeft, 0.4),
        (Channel::MouthLowerDownRight, 0.3),
        (Channel::MouthLeft, 0.2),
        (Channel::MouthPucker, 0.2),
    ]);
    let seen = camera.capture(&hold(&model, &asked));
    let seen_mirror = camera.capture(&hold(&model, &mirrored(&asked)));
    println!("{}\n{}", show("pose", &seen), show("mirror", &seen_mirror));
    let back = mirrored(&seen_mirror);
    for c in Channel::ALL {
        assert!(
            (seen.get(c) - back.get(c)).abs() <= 0.01,
            "{}: {} vs mirrored {}",
            c.arkit_name(),
            seen.get(c),
            back.get(c)
        );
    }
    // An exactly mirrored geometry reads exactly mirrored channels (the fit treats left and
    // right alike).
    let mut g = hold(&model, &asked);
    let names: Vec<String> = model.anchors().iter().map(|a| a.name.clone()).collect();
    let partner = |i: usize| -> usize {
        let n = &names[i];
        let swapped = if let Some(s) = n.strip_suffix("_left") {
            format!("{s}_right")
        } else if let Some(s) = n.strip_suffix("_right") {
            format!("{s}_left")
        } else {
            n.clone()
        };
        names.iter().position(|m| *m == swapped).unwrap()
    };
    let original = g.anchors_m.clone();
    for (i, p) in g.anchors_m.iter_mut().enumerate() {
        let q = original[partner(i)];
        *p = [-q[0], q[1], q[2]];
    }
    let exact = mirrored(&camera.capture(&g));
    let direct = camera.capture(&hold(&model, &asked));
    for c in Channel::ALL {
        if c == Channel::JawOpen {
            continue;
        }
        assert!(
            (exact.get(c) - direct.get(c)).abs() <= 1e-6,
            "{}: {} vs {}",
            c.arkit_name(),
            exact.get(c),
            direct.get(c)
        );
    }
}

#[test]
fn the_rest_pose_reads_as_rest_and_readings_stay_in_range() {
    let (model, camera) = camera();
    let seen = camera.capture(&hold(&model, &Pose::default()));
    let rest = others(&seen, &[], 0.02);
    assert!(rest.is_empty(), "rest read as {rest:?}");
    // Far beyond anything the mouth does: every reading still in [0, 1].
    let mut g = hold(&model, &Pose::default());
    for p in &mut g.anchors_m {
        p[1] += 0.05;
        p[2] -= 0.03;
    }
    g.jaw_angle_rad = 2.0;
    let wild = camera.capture(&g);
    assert!(
        Channel::ALL
            .iter()
            .all(|c| (0.0..=1.0).contains(&wild.get(*c)))
    );
    assert_eq!(wild.get(Channel::JawOpen), 1.0);
}

/// Each channel asked for alone at 0.5, held on head14, as the camera reads it (printed: the
/// table of the closing note). head14 makes these channels distinctly enough for the camera to
/// read each back as at least 0.3 of the 0.5: the jaw, smile, frown, dimple, pucker, the upper
/// lip's roll and rise, the lower lip's drop. The others it does not separate: stretch reads as
/// dimple (the contour holds the corner, which goes back more than out), funnel as pucker and
/// roll (the robot's lips do not protrude), close and the shrugs mostly as roll, press barely at
/// all — what a camera on this face would see, and what calibration has to answer.
#[test]
fn single_channels_as_the_camera_sees_them() {
    let (model, camera) = camera();
    let distinct = [
        Channel::JawOpen,
        Channel::MouthSmileLeft,
        Channel::MouthSmileRight,
        Channel::MouthFrownLeft,
        Channel::MouthFrownRight,
        Channel::MouthDimpleLeft,
        Channel::MouthDimpleRight,
        Channel::MouthPucker,
        Channel::MouthRollUpper,
        Channel::MouthUpperUpLeft,
        Channel::MouthUpperUpRight,
        Channel::MouthLowerDownLeft,
        Channel::MouthLowerDownRight,
    ];
    for c in Channel::ALL {
        let seen = camera.capture(&hold(&model, &pose(&[(c, 0.5)])));
        println!("{}", show(&format!("{} 0.5", c.arkit_name()), &seen));
        assert!(
            Channel::ALL
                .iter()
                .all(|x| (0.0..=1.0).contains(&seen.get(*x)))
        );
        if distinct.contains(&c) {
            assert!(
                seen.get(c) >= 0.3,
                "{} 0.5 read as {:.3}",
                c.arkit_name(),
                seen.get(c)
            );
        }
    }
}
