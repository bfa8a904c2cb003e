//! The recordings read back: the `.rrd` with Rerun's own decoder, the MCAP files with the `mcap`
//! reader, JSON messages against their schemas, CDR round trips; atomicity and determinism.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::io::BufReader;
use std::path::{Path, PathBuf};

use lipcore::blendshape::Channel;
use rerun::external::re_sdk_types::blueprint::archetypes::ViewBlueprint;
use rerun::log::{Chunk, LogMsg};
use rerun::{Scalars, SeriesLines, StoreKind, TextLog};
use serde_json::Value;

use super::synthetic::{self, SyntheticRun};
use super::*;

/// A fresh, empty directory for one test, removed when the test ends (pass or fail).
struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

fn scratch(test: &str) -> Scratch {
    let dir = std::env::temp_dir().join(format!("lipbench-record-{}-{test}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    Scratch(dir)
}

/// Names in `dir` that look like temporaries.
fn temporaries(dir: &Path) -> Vec<String> {
    fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect()
}

// --- .rrd ---------------------------------------------------------------------------------

/// What an `.rrd` holds, decoded with Rerun's decoder.
#[derive(Debug, Default)]
struct Rrd {
    recording_name: Option<String>,
    /// Rows per entity path in the recording store (static rows excluded).
    rows: BTreeMap<String, usize>,
    /// Entity paths with static data.
    static_paths: BTreeSet<String>,
    /// Scalar rows per entity, in time order: each row's instances.
    scalars: BTreeMap<String, Vec<Vec<f64>>>,
    /// The static series names (`SeriesLines`) per entity: the instances' names.
    series_names: BTreeMap<String, Vec<String>>,
    /// Time points (ns) per entity on the `time` timeline.
    times_ns: BTreeMap<String, Vec<i64>>,
    /// `/events` texts.
    events: Vec<String>,
    /// Entity paths of the blueprint store.
    blueprint_paths: BTreeSet<String>,
    /// View class identifiers in the blueprint (`3D`, `TimeSeries`, …).
    view_classes: Vec<String>,
    /// `(make_active, make_default)` of the blueprint activation, when sent.
    activation: Option<(bool, bool)>,
    /// Store kinds announced by `SetStoreInfo`, in order.
    stores: Vec<StoreKind>,
}

fn read_rrd(path: &Path) -> Rrd {
    let file = fs::File::open(path).unwrap();
    let mut out = Rrd::default();
    for msg in re_log_encoding::DecoderApp::decode_lazy(BufReader::new(file)) {
        match msg.unwrap() {
            LogMsg::SetStoreInfo(info) => out.stores.push(info.info.store_id.kind()),
            LogMsg::BlueprintActivationCommand(cmd) => {
                out.activation = Some((cmd.make_active, cmd.make_default));
            }
            LogMsg::ArrowMsg(store_id, arrow) => {
                let chunk = Chunk::from_arrow_msg(&arrow).unwrap();
                let path = chunk.entity_path().to_string();
                if store_id.kind() == StoreKind::Blueprint {
                    for classes in chunk.iter_slices::<String>(
                        ViewBlueprint::descriptor_class_identifier().component,
                    ) {
                        out.view_classes
                            .extend(classes.iter().map(|c| c.as_str().to_string()));
                    }
                    out.blueprint_paths.insert(path);
                    continue;
                }
                if chunk.is_static() {
                    out.static_paths.insert(path.clone());
                    for names in chunk
                        .iter_slices::<String>(rerun::RecordingInfo::descriptor_name().component)
                    {
                        out.recording_name = names.first().map(|n| n.as_str().to_string());
                    }
                    for names in
                        chunk.iter_slices::<String>(SeriesLines::descriptor_names().component)
                    {
                        out.series_names.insert(
                            path.clone(),
                            names.iter().map(|n| n.as_str().to_string()).collect(),
                        );
                    }
                    continue;
                }
                *out.rows.entry(path.clone()).or_default() += chunk.num_rows();
                if let Some(time) = chunk
                    .timelines()
                    .get(&rerun::TimelineName::from(rrd::TIMELINE))
                {
                    out.times_ns
                        .entry(path.clone())
                        .or_default()
                        .extend(time.times_raw().iter().copied());
                }
                for values in chunk.iter_slices::<f64>(Scalars::descriptor_scalars().component) {
                    out.scalars
                        .entry(path.clone())
                        .or_default()
                        .push(values.to_vec());
                }
                for texts in chunk.iter_slices::<String>(TextLog::descriptor_text().component) {
                    out.events
                        .extend(texts.iter().map(|t| t.as_str().to_string()));
                }
            }
        }
    }
    out
}

/// Temporal rows of one component of one entity, in time order: (time on `time` in ns, the
/// row's values).
fn component_rows<C: rerun::Component>(
    path: &Path,
    entity: &str,
    component: rerun::ComponentIdentifier,
) -> Vec<(i64, Vec<C>)> {
    let file = fs::File::open(path).unwrap();
    let timeline = rerun::TimelineName::from(rrd::TIMELINE);
    let mut rows = Vec::new();
    for msg in re_log_encoding::DecoderApp::decode_lazy(BufReader::new(file)) {
        let LogMsg::ArrowMsg(store_id, arrow) = msg.unwrap() else {
            continue;
        };
        let chunk = Chunk::from_arrow_msg(&arrow).unwrap();
        if store_id.kind() != StoreKind::Recording
            || chunk.is_static()
            || chunk.entity_path().to_string() != entity
        {
            continue;
        }
        let times = chunk.iter_component_indices(timeline, component);
        let values = chunk.iter_component::<C>(component);
        rows.extend(
            times
                .zip(values)
                .map(|((t, _), v)| (t.as_i64(), v.to_vec())),
        );
    }
    rows.sort_by_key(|(t, _)| *t);
    rows
}

/// The static value of one component of one entity.
fn static_component<C: rerun::Component>(
    path: &Path,
    entity: &str,
    component: rerun::ComponentIdentifier,
) -> Option<Vec<C>> {
    let file = fs::File::open(path).unwrap();
    let mut found = None;
    for msg in re_log_encoding::DecoderApp::decode_lazy(BufReader::new(file)) {
        let LogMsg::ArrowMsg(_, arrow) = msg.unwrap() else {
            continue;
        };
        let chunk = Chunk::from_arrow_msg(&arrow).unwrap();
        if chunk.is_static()
            && chunk.entity_path().to_string() == entity
            && let Some(v) = chunk.iter_component::<C>(component).next()
        {
            found = Some(v.to_vec());
        }
    }
    found
}

/// The row the viewer shows at `t_ns` (latest at): the last one at or before it.
fn latest_at<T>(rows: &[(i64, T)], t_ns: i64) -> Option<&T> {
    let i = rows.partition_point(|(t, _)| *t <= t_ns);
    i.checked_sub(1).and_then(|i| rows.get(i)).map(|(_, v)| v)
}

fn ns(t_s: f64) -> i64 {
    (t_s * 1e9).round() as i64
}

/// A source's series as read back (`rows`: time ns, the row's instances) against the series
/// it was made from (`columns[k]`, instance `k`, sampled at `times_s`):
/// - every row is an input sample, instance for instance (bits);
/// - the first and the last samples are rows;
/// - the latest-at row at every sample's time is that sample's, exactly;
/// - where samples were left out between two rows, the two rows are equal (so the lines drawn
///   between them are the lines through the samples left out);
/// - minimal: no three consecutive rows are equal (the middle one would add nothing).
fn check_series(entity: &str, rows: &[(i64, Vec<f64>)], times_s: &[f64], columns: &[&[f64]]) {
    let bits = |row: &[f64]| row.iter().map(|v| v.to_bits()).collect::<Vec<u64>>();
    let sample = |i: usize| columns.iter().map(|c| c[i].to_bits()).collect::<Vec<u64>>();
    for c in columns {
        assert_eq!(times_s.len(), c.len(), "{entity}");
    }
    let times_ns: Vec<i64> = times_s.iter().map(|&t| ns(t)).collect();
    let index: Vec<usize> = rows
        .iter()
        .map(|(t, v)| {
            let i = times_ns
                .iter()
                .position(|s| s == t)
                .unwrap_or_else(|| panic!("{entity}: row at {t} ns is no sample"));
            assert_eq!(bits(v), sample(i), "{entity}: row {i}");
            i
        })
        .collect();
    assert_eq!(index.first(), Some(&0), "{entity}: first sample");
    assert_eq!(
        index.last(),
        Some(&(times_s.len() - 1)),
        "{entity}: last sample"
    );
    for (i, t) in times_ns.iter().enumerate() {
        let shown = latest_at(rows, *t).map(|v| bits(v));
        assert_eq!(shown, Some(sample(i)), "{entity} at {t} ns");
    }
    for (w, r) in index.windows(2).zip(rows.windows(2)) {
        assert!(w[0] < w[1], "{entity}: rows in time order");
        if w[1] > w[0] + 1 {
            assert_eq!(
                bits(&r[0].1),
                bits(&r[1].1),
                "{entity}: samples {w:?} left out"
            );
        }
    }
    for r in rows.windows(3) {
        assert!(
            !(bits(&r[0].1) == bits(&r[1].1) && bits(&r[1].1) == bits(&r[2].1)),
            "{entity}: redundant row at {} ns",
            r[1].0
        );
    }
}

/// A 3D component as read back (`rows`) against what each frame has (`frames`: time ns, value),
/// as bits: at every frame's time the viewer shows that frame's value, and no row repeats the
/// one before it (it would show nothing new). Together: the rows are exactly the first frame
/// and the frames that change.
fn check_latest_at(entity: &str, rows: &[(i64, Vec<u32>)], frames: &[(i64, Vec<u32>)]) {
    for (t, expected) in frames {
        assert_eq!(latest_at(rows, *t), Some(expected), "{entity} at {t} ns");
    }
    for r in rows.windows(2) {
        assert!(r[0].0 < r[1].0, "{entity}: rows in time order");
        assert_ne!(r[0].1, r[1].1, "{entity}: row at {} ns repeats", r[1].0);
    }
}

fn f32_bits<'a>(values: impl IntoIterator<Item = &'a f32>) -> Vec<u32> {
    values.into_iter().map(|v| v.to_bits()).collect()
}

fn strip_bits(strips: &[rerun::components::LineStrip3D]) -> Vec<u32> {
    strips
        .iter()
        .flat_map(|s| s.0.iter().flat_map(|p| p.0))
        .map(f32::to_bits)
        .collect()
}

/// A run whose mouth holds still for a while (frames 100–130 repeat frame 100, cable colours
/// included) and whose generated `jawLeft` is identically zero, as in real runs.
fn run_with_still_stretches(duration_s: f64) -> SyntheticRun {
    let mut run = synthetic::run(duration_s);
    let still = run.mouth.frames[100].clone();
    for frame in &mut run.mouth.frames[101..=130] {
        *frame = MouthFrame {
            time_s: frame.time_s,
            ..still.clone()
        };
    }
    // The jaw actuator, which the synthetic jaw follows, holds still with it.
    let jaw = &mut run.actuators[0].position_rad;
    let held = jaw[100];
    jaw[101..=130].fill(held);
    for pose in &mut run.generated.frames {
        pose.set(Channel::JawLeft, 0.0);
    }
    run
}

#[test]
fn rrd_holds_every_entity_exactly_and_a_blueprint() {
    let run = run_with_still_stretches(10.0);
    let dir = scratch("rrd-content");
    let path = dir.join(RRD_FILE);
    rrd::write(&path, &run.record()).unwrap();
    assert!(temporaries(&dir).is_empty());
    let rrd = read_rrd(&path);

    // Every source is one entity whose instances are its channels (named in the legend): its
    // kept rows reproduce every channel exactly.
    let frames = run.generated.len();
    let frame_times: Vec<f64> = (0..frames).map(|i| run.generated.time_s(i)).collect();
    // Per entity: sample times, series names, the series.
    type Source<'a> = (&'a [f64], Vec<String>, Vec<Vec<f64>>);
    let mut series: BTreeMap<String, Source> = BTreeMap::new();
    let channel_names: Vec<String> = Channel::ALL
        .iter()
        .map(|c| c.arkit_name().to_string())
        .collect();
    for (source, t) in [
        ("generated", &run.generated),
        ("achieved", &run.achieved),
        ("capture", &run.capture),
    ] {
        series.insert(
            format!("/blendshapes/{source}"),
            (
                &frame_times,
                channel_names.clone(),
                Channel::ALL.iter().map(|&c| t.channel(c)).collect(),
            ),
        );
    }
    let actuator_names: Vec<String> = run.actuators.iter().map(|a| a.name.clone()).collect();
    for (field, name) in rrd::ACTUATOR_FIELDS.iter().enumerate() {
        let columns = run
            .actuators
            .iter()
            .map(|a| {
                [
                    &a.command_rad,
                    &a.position_rad,
                    &a.torque_nm,
                    &a.utilisation,
                ][field]
                    .clone()
            })
            .collect();
        series.insert(
            format!("/actuators/{name}"),
            (&run.actuator_times_s, actuator_names.clone(), columns),
        );
    }
    let dbfs: Vec<f64> = run.energy.iter().map(|&v| rrd::dbfs(v)).collect();
    series.insert(
        "/audio/rms".to_string(),
        (
            &run.energy_times_s,
            vec!["rms".to_string()],
            vec![run.energy.clone()],
        ),
    );
    series.insert(
        "/audio/rms_dbfs".to_string(),
        (
            &run.energy_times_s,
            vec!["rms dBFS".to_string()],
            vec![dbfs],
        ),
    );
    for (entity, (times_s, names, columns)) in &series {
        assert_eq!(&rrd.series_names[entity], names, "{entity}");
        let rows: Vec<(i64, Vec<f64>)> = rrd.times_ns[entity]
            .iter()
            .copied()
            .zip(rrd.scalars[entity].iter().cloned())
            .collect();
        assert_eq!(rows.len(), rrd.rows[entity], "{entity}");
        let columns: Vec<&[f64]> = columns.iter().map(Vec::as_slice).collect();
        check_series(entity, &rows, times_s, &columns);
    }
    // Fewer rows than samples where a whole source rests: the synthetic speech has pauses,
    // where the generated motion rests, and the mouth holds still for 30 frames.
    assert!(
        rrd.rows["/blendshapes/generated"] < frames,
        "{}",
        rrd.rows["/blendshapes/generated"]
    );

    let mut entities: BTreeSet<String> = series.keys().cloned().collect();
    for entity in [
        "/mouth/jaw",
        "/mouth/lips",
        "/mouth/cables",
        "/mouth/jaw/cables",
        "/mouth/four_bar",
        "/events",
    ] {
        entities.insert(entity.to_string());
    }
    assert_eq!(rrd.rows.keys().cloned().collect::<BTreeSet<_>>(), entities);
    assert_eq!(
        rrd.rows["/events"],
        run.syllables.len() + run.episodes.len()
    );

    for path in [
        "/mouth",
        "/mouth/skull",
        "/mouth/jaw",
        "/mouth/lips",
        "/mouth/cables",
        "/mouth/jaw/cables",
        "/metrics",
    ] {
        assert!(
            rrd.static_paths.contains(path),
            "{path} not static: {:?}",
            rrd.static_paths
        );
    }
    assert_eq!(rrd.recording_name.as_deref(), Some("synthetic"));

    // Times survive, on the `time` timeline.
    assert_eq!(rrd.times_ns["/blendshapes/generated"][0], 0);

    // Events: syllables with pinyin, episodes with subject and limit, in time order.
    assert!(
        rrd.events
            .iter()
            .any(|e| e.starts_with("爸 ba4 [V1_BPM V8_A]"))
    );
    assert!(
        rrd.events
            .iter()
            .any(|e| e.starts_with("saturation: jaw: torque limit"))
    );
    let event_times = &rrd.times_ns["/events"];
    assert!(event_times.windows(2).all(|w| w[0] <= w[1]));

    // The blueprint travels in the same file, with the command that activates it. (Its position
    // among the data chunks is up to the SDK's threads; the viewer activates it once complete.)
    assert!(
        rrd.stores.contains(&StoreKind::Blueprint),
        "{:?}",
        rrd.stores
    );
    assert!(
        rrd.stores.contains(&StoreKind::Recording),
        "{:?}",
        rrd.stores
    );
    assert_eq!(rrd.activation, Some((true, true)));
    let mut classes = rrd.view_classes.clone();
    classes.sort();
    assert_eq!(
        classes,
        [
            "3D",
            "TextDocument",
            "TextLog",
            // jawOpen of the sources, utilisation, a plot per source, command, position, torque
            "TimeSeries",
            "TimeSeries",
            "TimeSeries",
            "TimeSeries",
            "TimeSeries",
            "TimeSeries",
            "TimeSeries",
            "TimeSeries"
        ]
    );
    assert!(
        rrd.blueprint_paths.contains("/viewport"),
        "{:?}",
        rrd.blueprint_paths
    );
}

#[test]
fn rrd_mouth_shows_every_frame_exactly() {
    let run = run_with_still_stretches(10.0);
    let dir = scratch("rrd-mouth");
    let path = dir.join(RRD_FILE);
    rrd::write(&path, &run.record()).unwrap();
    let frames = &run.mouth.frames;
    let frame_ns: Vec<i64> = frames.iter().map(|f| ns(f.time_s)).collect();
    let expected = |value: &dyn Fn(&MouthFrame) -> Vec<u32>| -> Vec<(i64, Vec<u32>)> {
        frame_ns
            .iter()
            .copied()
            .zip(frames.iter().map(value))
            .collect()
    };

    // The jaw: a static outline placed by a pose per frame lands where the jaw is.
    use rerun::components::{Color, LineStrip3D, Position3D, RotationQuat, Translation3D};
    use rerun::{Arrows3D, LineStrips3D, Points3D, Transform3D};
    let outline = static_component::<LineStrip3D>(
        &path,
        "/mouth/jaw",
        LineStrips3D::descriptor_strips().component,
    )
    .unwrap();
    assert_eq!(outline.len(), 1);
    let outline: Vec<Point3> = outline[0].0.iter().map(|p| p.0).collect();
    assert_eq!(outline, run.mouth.jaw_outline_m);
    let translations = component_rows::<Translation3D>(
        &path,
        "/mouth/jaw",
        Transform3D::descriptor_translation().component,
    );
    let rotations = component_rows::<RotationQuat>(
        &path,
        "/mouth/jaw",
        Transform3D::descriptor_quaternion().component,
    );
    assert_eq!(translations.len(), rotations.len());
    assert!(
        translations.len() < frames.len(),
        "still frames are left out"
    );
    let poses: Vec<(i64, Vec<u32>)> = translations
        .iter()
        .zip(&rotations)
        .map(|((t, tr), (t2, q))| {
            assert_eq!(t, t2);
            assert_eq!((tr.len(), q.len()), (1, 1));
            (*t, f32_bits(tr[0].0.0.iter().chain(&q[0].0.0)))
        })
        .collect();
    check_latest_at(
        "/mouth/jaw pose",
        &poses,
        &expected(&|f| {
            let p = f.world_from_jaw;
            f32_bits(p.translation_m.iter().chain(&p.rotation_xyzw))
        }),
    );
    for (i, frame) in frames.iter().enumerate() {
        let world = synthetic::jaw_outline_world(&run, i);
        let pose = frame.world_from_jaw;
        for (p, w) in outline.iter().zip(&world) {
            let placed = pose.apply(*p);
            for (a, b) in placed.iter().zip(w) {
                assert!((a - b).abs() < 1e-6, "frame {i}: {placed:?} vs {w:?}");
            }
        }
    }

    // The lips and the linkage: at every frame the viewer shows that frame.
    let strips = |entity: &str| -> Vec<(i64, Vec<u32>)> {
        component_rows::<LineStrip3D>(&path, entity, LineStrips3D::descriptor_strips().component)
            .into_iter()
            .map(|(t, s)| (t, strip_bits(&s)))
            .collect()
    };
    let points = |p: &[Point3]| f32_bits(p.iter().flatten());
    let lips = strips("/mouth/lips");
    assert!(lips.len() <= frames.len() - 30, "{}", lips.len());
    check_latest_at(
        "/mouth/lips",
        &lips,
        &expected(&|f| {
            let mut bits = points(&run.mouth.upper_lip(f));
            bits.extend(points(&run.mouth.lower_lip(f)));
            bits
        }),
    );
    // Every anchor is on a lip (the synthetic mouth's are): the lips' vertices are the anchors,
    // exactly, so no separate anchor points are recorded.
    let on_lips: BTreeSet<usize> = run
        .mouth
        .upper_contour
        .iter()
        .chain(&run.mouth.lower_contour)
        .copied()
        .collect();
    assert_eq!(on_lips.len(), run.mouth.anchor_names.len());
    assert!(
        component_rows::<Position3D>(
            &path,
            "/mouth/anchors",
            Points3D::descriptor_positions().component
        )
        .is_empty()
    );
    let four_bar = |f: &MouthFrame| {
        let l = f.four_bar.unwrap();
        points(&[l.horn_pivot_m, l.horn_tip_m, l.rod_jaw_end_m, l.jaw_hinge_m])
    };
    check_latest_at(
        "/mouth/four_bar",
        &strips("/mouth/four_bar"),
        &expected(&four_bar),
    );

    // The cables: arrows from their routing points, static in their body's frame, to their
    // anchors, coloured by tension. Skull-routed cables are in the skull frame, jaw-routed ones
    // under the jaw (in its frame): placed by the jaw's pose, each arrow runs from the frame's
    // routing point to the frame's anchor.
    use rerun::components::Vector3D;
    for (body, entity) in [
        (RoutingBody::Skull, "/mouth/cables"),
        (RoutingBody::Jaw, "/mouth/jaw/cables"),
    ] {
        let cables: Vec<usize> = (0..run.mouth.cables.len())
            .filter(|&i| run.mouth.cables[i].routing_body == body)
            .collect();
        assert!(!cables.is_empty(), "{entity}");
        let origins =
            static_component::<Position3D>(&path, entity, Arrows3D::descriptor_origins().component)
                .unwrap();
        let origins: Vec<Point3> = origins.iter().map(|p| p.0.0).collect();
        let expected_origins: Vec<Point3> = cables
            .iter()
            .map(|&i| run.mouth.cables[i].routing_point_m)
            .collect();
        assert_eq!(origins, expected_origins, "{entity}");
        let vectors =
            component_rows::<Vector3D>(&path, entity, Arrows3D::descriptor_vectors().component);
        let cable_colors =
            component_rows::<Color>(&path, entity, Arrows3D::descriptor_colors().component);
        assert_eq!(vectors.len(), cable_colors.len(), "{entity}");
        assert!(
            vectors.len() <= frames.len() - 30,
            "{entity}: {}",
            vectors.len()
        );
        let colour_rows: Vec<(i64, Vec<u32>)> = cable_colors
            .iter()
            .map(|(t, c)| (*t, c.iter().map(|c| c.0.0).collect()))
            .collect();
        check_latest_at(
            &format!("{entity} colours"),
            &colour_rows,
            &expected(&|f| {
                cables
                    .iter()
                    .map(|&i| {
                        let (c, info) = (&f.cables[i], &run.mouth.cables[i]);
                        u32::from_be_bytes(colors::cable(c.tension_n, info.max_tension_n, c.slack))
                    })
                    .collect()
            }),
        );
        for (frame, t) in frames.iter().zip(&frame_ns) {
            let shown = latest_at(&vectors, *t).unwrap();
            for ((&i, origin), vector) in cables.iter().zip(&origins).zip(shown) {
                let tip: Point3 = [0, 1, 2].map(|k| origin[k] + vector.0.0[k]);
                let (start, end) = match body {
                    RoutingBody::Skull => (*origin, tip),
                    RoutingBody::Jaw => (
                        frame.world_from_jaw.apply(*origin),
                        frame.world_from_jaw.apply(tip),
                    ),
                };
                let info = &run.mouth.cables[i];
                for (drawn, wanted) in [
                    (start, frame.cables[i].routing_m),
                    (end, run.mouth.cable_anchor(frame, info)),
                ] {
                    for (a, b) in drawn.iter().zip(&wanted) {
                        assert!(
                            (a - b).abs() < 1e-6,
                            "{entity} {}: {drawn:?} vs {wanted:?}",
                            info.name
                        );
                    }
                }
            }
        }
    }
}

proptest::proptest! {
    /// The kept rows of any series — drawn from a few values so that stretches of equal values
    /// are common, NaN and both zeros included — reproduce it exactly, and are the fewest that
    /// do (see `check_series`).
    #[test]
    fn kept_rows_reproduce_any_series_exactly(
        picks in proptest::collection::vec(0usize..5, 0..60),
    ) {
        let palette = [0.0, -0.0, 1.0, f64::NAN, 0.25];
        let values: Vec<f64> = picks.iter().map(|&k| palette[k]).collect();
        let times_s: Vec<f64> = (0..values.len()).map(|i| i as f64 / 60.0).collect();
        let kept = rrd::kept_rows(values.len(), |i, j| values[i].to_bits() == values[j].to_bits());
        let rows: Vec<(i64, Vec<f64>)> =
            kept.iter().map(|&i| (ns(times_s[i]), vec![values[i]])).collect();
        if values.is_empty() {
            proptest::prop_assert!(kept.is_empty());
        } else {
            check_series("series", &rows, &times_s, &[&values]);
        }
    }

    /// `apply_inverse` undoes `apply` for any pose (the jaw-routed cables are drawn in the jaw
    /// frame through it).
    #[test]
    fn apply_inverse_undoes_apply(
        q in proptest::array::uniform4(-1.0f32..1.0),
        t in proptest::array::uniform3(-0.1f32..0.1),
        p in proptest::array::uniform3(-0.1f32..0.1),
    ) {
        let norm = q.iter().map(|c| c * c).sum::<f32>().sqrt();
        proptest::prop_assume!(norm > 0.1);
        let pose = RigidTransform {
            translation_m: t,
            rotation_xyzw: q.map(|c| c / norm),
        };
        let back = pose.apply_inverse(pose.apply(p));
        for (a, b) in back.iter().zip(&p) {
            proptest::prop_assert!((a - b).abs() < 1e-6, "{back:?} vs {p:?}");
        }
    }

    /// The same for a source of two series: a row is left out only where both rest.
    #[test]
    fn kept_rows_reproduce_any_pair_of_series_exactly(
        picks in proptest::collection::vec((0usize..3, 0usize..3), 1..60),
    ) {
        let palette = [0.0, 1.0, f64::NAN];
        let a: Vec<f64> = picks.iter().map(|&(k, _)| palette[k]).collect();
        let b: Vec<f64> = picks.iter().map(|&(_, k)| palette[k]).collect();
        let times_s: Vec<f64> = (0..a.len()).map(|i| i as f64 / 60.0).collect();
        let same = |i: usize, j: usize| {
            a[i].to_bits() == a[j].to_bits() && b[i].to_bits() == b[j].to_bits()
        };
        let rows: Vec<(i64, Vec<f64>)> = rrd::kept_rows(a.len(), same)
            .into_iter()
            .map(|i| (ns(times_s[i]), vec![a[i], b[i]]))
            .collect();
        check_series("pair", &rows, &times_s, &[&a, &b]);
    }
}

/// The mouth's frames go to the recording a chunk at a time: a frame that repeats the last one
/// of the chunk before is left out like any other repeat, and the first frame of all is kept.
#[test]
fn mouth_frames_left_out_across_chunks() {
    let frames: Vec<MouthFrame> = [0.0f32, 0.0, 1.0, 1.0, 1.0, 2.0]
        .iter()
        .enumerate()
        .map(|(i, &x)| MouthFrame {
            time_s: i as f64,
            anchors_m: vec![[x, 0.0, 0.0]],
            ..MouthFrame::default()
        })
        .collect();
    let cows: Vec<Cow<'_, MouthFrame>> = frames.iter().map(Cow::Borrowed).collect();
    let shown = |f: &MouthFrame| f.anchors_m[0][0];
    let same = |a: &f32, b: &f32| a.to_bits() == b.to_bits();
    let mut previous = None;
    let mut kept = Vec::new();
    for chunk in cows.chunks(3) {
        kept.extend(
            rrd::changed(chunk, &mut previous, shown, same)
                .iter()
                .map(|(f, x)| (f.time_s, *x)),
        );
    }
    assert_eq!(kept, [(0.0, 0.0), (2.0, 1.0), (5.0, 2.0)]);
}

#[test]
fn kept_rows_of_simple_series() {
    let check = |values: &[f64], expected: &[usize]| {
        let kept = rrd::kept_rows(values.len(), |i, j| {
            values[i].to_bits() == values[j].to_bits()
        });
        assert_eq!(kept, expected, "{values:?}");
    };
    check(&[], &[]);
    check(&[3.0], &[0]);
    check(&[0.0; 10], &[0, 9]);
    check(&[0.0, 0.0, 0.0, 1.0, 2.0, 2.0, 2.0, 2.0], &[0, 2, 3, 4, 7]);
    check(&[1.0, 2.0, 3.0], &[0, 1, 2]);
    check(&[0.0, -0.0, 0.0], &[0, 1, 2]);
    check(&[f64::NAN; 4], &[0, 3]);
}

#[test]
fn rrd_of_a_generate_only_run_has_no_simulation_entities() {
    let run = synthetic::run(2.0);
    let dir = scratch("rrd-generated-only");
    let path = dir.join(RRD_FILE);
    rrd::write(&path, &run.generated_only()).unwrap();
    let rrd = read_rrd(&path);
    assert!(rrd.rows.keys().all(|p| !p.starts_with("/actuators")
        && !p.starts_with("/mouth")
        && !p.contains("/achieved")
        && !p.contains("/capture")));
    assert_eq!(rrd.series_names["/blendshapes/generated"].len(), 27);
    let mut classes = rrd.view_classes.clone();
    classes.sort();
    // jawOpen, the generated source's plot, the events
    assert_eq!(classes, ["TextLog", "TimeSeries", "TimeSeries"]);
}

/// Issue 15: the layout's size. The synthetic run has every source (a capture too), 14
/// actuators and a mouth of 13 anchors and cables moving in every frame: 4.77 MB a minute when
/// this test was written (the `passage` scenario, without a capture: 4.94; see `rrd.rs`).
/// Fails when a change to the layout costs a sixth more.
#[test]
fn rrd_size_per_minute_stays_under_the_layouts_budget() {
    let run = synthetic::run(60.0);
    let dir = scratch("rrd-size");
    let path = dir.join(RRD_FILE);
    rrd::write(&path, &run.record()).unwrap();
    let mb_per_min = fs::metadata(&path).unwrap().len() as f64 / 1e6;
    println!("synthetic 60 s run: {mb_per_min:.2} MB per minute");
    assert!(mb_per_min < 5.5, "{mb_per_min:.2} MB per minute");
}

#[test]
fn a_truncated_rrd_is_caught_by_the_footer_check() {
    let run = synthetic::run(1.0);
    let dir = scratch("rrd-truncated");
    let path = dir.join(RRD_FILE);
    rrd::write(&path, &run.record()).unwrap();
    let bytes = fs::read(&path).unwrap();
    for cut in [1, 20, bytes.len() / 2] {
        let truncated = dir.join(format!("cut-{cut}.rrd"));
        fs::write(&truncated, &bytes[..bytes.len() - cut]).unwrap();
        let err = rrd::check_footer(&truncated).unwrap_err();
        assert!(matches!(err, RecordError::Incomplete { .. }), "{err}");
        assert!(err.to_string().contains(&format!("cut-{cut}.rrd")), "{err}");
    }
    rrd::check_footer(&path).unwrap();
}

/// Regression: with rerun's own file sink a write error left a flush unanswered, and
/// `lipbench run` into a full disk hung for ever.
#[test]
fn a_full_disk_fails_the_rrd_with_its_io_error_at_once() {
    let (done, result) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let run = synthetic::run(20.0);
        let disk = super::rrd_sink::FullDisk {
            written: Vec::new(),
            room: 100_000,
        };
        done.send(
            rrd::encode(Path::new("out/recording.rrd"), disk, &run.record()).map(|d| d.written),
        )
        .unwrap();
    });
    let result = result
        .recv_timeout(std::time::Duration::from_secs(120))
        .expect("the .rrd writer did not return in 120 s");
    let err = result.expect_err("encoded into a full disk");
    assert!(matches!(err, RecordError::Io(_)), "{err:?}");
    let message = err.to_string();
    assert!(
        message.starts_with("out/recording.rrd: cannot write: "),
        "{message}"
    );
    assert!(message.contains("no storage space"), "{message}");
}

// --- MCAP ---------------------------------------------------------------------------------

/// A channel as read back: schema name, schema encoding, schema data, message encoding,
/// channel metadata.
type ChannelInfo = (String, String, Vec<u8>, String, BTreeMap<String, String>);
/// A message as read back: log time, publish time, sequence, data.
type Message = (u64, u64, u32, Vec<u8>);

struct Mcap {
    profile: String,
    library: String,
    /// Per topic.
    channels: BTreeMap<String, ChannelInfo>,
    /// Per topic, in file order.
    messages: BTreeMap<String, Vec<Message>>,
    /// Log times of all messages, in file order.
    log_times: Vec<u64>,
    /// Per topic message counts from the summary's statistics.
    stats_counts: BTreeMap<String, u64>,
    compressions: BTreeSet<String>,
    metadata: Vec<mcap::records::Metadata>,
}

fn read_mcap(path: &Path) -> Mcap {
    let bytes = fs::read(path).unwrap();
    let mut profile = String::new();
    let mut library = String::new();
    let mut metadata = Vec::new();
    for record in mcap::read::LinearReader::new(&bytes).unwrap() {
        match record.unwrap() {
            mcap::records::Record::Header(h) => {
                profile = h.profile;
                library = h.library;
            }
            mcap::records::Record::Metadata(m) => metadata.push(m),
            _ => {}
        }
    }
    let mut channels = BTreeMap::new();
    let mut messages: BTreeMap<String, Vec<_>> = BTreeMap::new();
    let mut log_times = Vec::new();
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        let ch = &msg.channel;
        let schema = ch.schema.as_ref().unwrap();
        channels.entry(ch.topic.clone()).or_insert_with(|| {
            (
                schema.name.clone(),
                schema.encoding.clone(),
                schema.data.to_vec(),
                ch.message_encoding.clone(),
                ch.metadata.clone(),
            )
        });
        log_times.push(msg.log_time);
        messages.entry(ch.topic.clone()).or_default().push((
            msg.log_time,
            msg.publish_time,
            msg.sequence,
            msg.data.to_vec(),
        ));
    }
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let stats = summary.stats.unwrap();
    let stats_counts = stats
        .channel_message_counts
        .iter()
        .map(|(id, n)| (summary.channels[id].topic.clone(), *n))
        .collect();
    let compressions = summary
        .chunk_indexes
        .iter()
        .map(|c| c.compression.clone())
        .collect();
    Mcap {
        profile,
        library,
        channels,
        messages,
        log_times,
        stats_counts,
        compressions,
        metadata,
    }
}

/// Checks `value` against the subset of JSON Schema our schemas use: `type`, `properties`,
/// `required`, `items`, `oneOf` with `const`, `minimum`, `maximum`. Stricter than JSON Schema in
/// one way: a property the schema does not declare is an error (it would be a typo).
fn validate_json(schema: &Value, value: &Value, at: &str) -> Result<(), String> {
    if let Some(options) = schema.get("oneOf").and_then(Value::as_array) {
        let matching = options
            .iter()
            .filter(|o| validate_json(o, value, at).is_ok())
            .count();
        return if matching == 1 {
            Ok(())
        } else {
            Err(format!("{at}: {value} matches {matching} of oneOf"))
        };
    }
    if let Some(c) = schema.get("const") {
        return if c == value {
            Ok(())
        } else {
            Err(format!("{at}: {value} is not {c}"))
        };
    }
    if let Some(ty) = schema.get("type") {
        let types: Vec<&str> = match ty {
            Value::String(s) => vec![s.as_str()],
            Value::Array(a) => a.iter().filter_map(Value::as_str).collect(),
            _ => return Err(format!("{at}: bad type {ty}")),
        };
        let ok = types.iter().any(|t| match *t {
            "object" => value.is_object(),
            "array" => value.is_array(),
            "string" => value.is_string(),
            "number" => value.is_number(),
            "integer" => value.is_u64() || value.is_i64(),
            "boolean" => value.is_boolean(),
            "null" => value.is_null(),
            _ => false,
        });
        if !ok {
            return Err(format!("{at}: {value} is not {ty}"));
        }
    }
    if let (Some(min), Some(v)) = (
        schema.get("minimum").and_then(Value::as_f64),
        value.as_f64(),
    ) && v < min
    {
        return Err(format!("{at}: {v} < {min}"));
    }
    if let (Some(max), Some(v)) = (
        schema.get("maximum").and_then(Value::as_f64),
        value.as_f64(),
    ) && v > max
    {
        return Err(format!("{at}: {v} > {max}"));
    }
    if let Some(object) = value.as_object() {
        let properties = schema.get("properties").and_then(Value::as_object);
        for key in schema
            .get("required")
            .and_then(Value::as_array)
            .into_iter()
            .flatten()
            .filter_map(Value::as_str)
        {
            if !object.contains_key(key) {
                return Err(format!("{at}: missing {key}"));
            }
        }
        for (key, v) in object {
            let Some(sub) = properties.and_then(|p| p.get(key)) else {
                return Err(format!("{at}: undeclared property {key}"));
            };
            validate_json(sub, v, &format!("{at}.{key}"))?;
        }
    }
    if let (Some(items), Some(array)) = (schema.get("items"), value.as_array()) {
        for (i, v) in array.iter().enumerate() {
            validate_json(items, v, &format!("{at}[{i}]"))?;
        }
    }
    Ok(())
}

/// Equal within one unit in the last place: the writer prints the shortest round-trip form,
/// but serde_json's default (fast) parser may land one ulp off.
fn assert_close(got: f64, expected: f64) {
    let ulp = f64::EPSILON * expected.abs().max(f64::MIN_POSITIVE);
    assert!((got - expected).abs() <= ulp, "{got} != {expected}");
}

fn json(data: &[u8]) -> Value {
    serde_json::from_slice(data).unwrap()
}

#[test]
fn mcap_has_every_topic_with_schemas_and_one_message_per_frame() {
    let run = synthetic::run(10.0);
    let dir = scratch("mcap-content");
    let path = dir.join(MCAP_FILE);
    mcap_json::write(&path, &run.record()).unwrap();
    assert!(temporaries(&dir).is_empty());
    let m = read_mcap(&path);

    assert_eq!(m.profile, "");
    assert!(m.library.starts_with("lipbench "), "{}", m.library);
    assert_eq!(m.compressions, BTreeSet::from(["zstd".to_string()]));
    assert_eq!(m.metadata.len(), 1);
    assert_eq!(m.metadata[0].metadata["run"], "synthetic");

    let frames = run.generated.len();
    let events = run.syllables.len() + run.episodes.len();
    let expected: BTreeMap<&str, (&str, usize)> = BTreeMap::from([
        ("/lip/generated", ("lipbench.Blendshapes", frames)),
        ("/lip/achieved", ("lipbench.Blendshapes", frames)),
        ("/lip/capture", ("lipbench.Blendshapes", frames)),
        ("/actuators/command", ("lipbench.ActuatorCommand", frames)),
        ("/actuators/state", ("lipbench.ActuatorState", frames)),
        ("/audio/rms", ("lipbench.AudioEnergy", run.energy.len())),
        ("/events", ("foxglove.Log", events)),
        ("/mouth", ("foxglove.SceneUpdate", run.mouth.frames.len())),
        ("/mouth/skull", ("foxglove.SceneUpdate", 1)),
        ("/metrics", ("lipbench.CaptureMetrics", 1)),
    ]);
    let topics: Vec<&str> = m.channels.keys().map(String::as_str).collect();
    let expected_topics: Vec<&str> = expected.keys().copied().collect();
    assert_eq!(topics, expected_topics);
    for (topic, (schema_name, count)) in &expected {
        let (name, encoding, _, message_encoding, _) = &m.channels[*topic];
        assert_eq!(name, schema_name, "{topic}");
        assert_eq!(encoding, "jsonschema", "{topic}");
        assert_eq!(message_encoding, "json", "{topic}");
        assert_eq!(m.messages[*topic].len(), *count, "{topic}");
        assert_eq!(m.stats_counts[*topic], *count as u64, "{topic}");
    }

    // Every message decodes and validates against its channel's schema; log time = publish
    // time = the message's own timestamp; sequences count up per topic.
    for (topic, messages) in &m.messages {
        let schema = json(&m.channels[topic].2);
        for (i, (log_time, publish_time, sequence, data)) in messages.iter().enumerate() {
            let value = json(data);
            validate_json(&schema, &value, &format!("{topic}[{i}]")).unwrap();
            assert_eq!(log_time, publish_time);
            assert_eq!(*sequence as usize, i);
            let stamp = if topic.starts_with("/mouth") {
                &value["entities"][0]["timestamp"]
            } else {
                &value["timestamp"]
            };
            let ns =
                stamp["sec"].as_u64().unwrap() * 1_000_000_000 + stamp["nsec"].as_u64().unwrap();
            assert_eq!(ns, *log_time, "{topic}[{i}]");
        }
    }
    // Written in log-time order, so streaming readers need no sort.
    assert!(m.log_times.windows(2).all(|w| w[0] <= w[1]));

    // Content: blendshapes by name, actuators by index, Foxglove log levels, the scene.
    let frame = 100;
    let generated = json(&m.messages["/lip/generated"][frame].3);
    for c in Channel::ALL {
        assert_close(
            generated[c.arkit_name()].as_f64().unwrap(),
            run.generated.frames[frame].get(c),
        );
    }
    let state = json(&m.messages["/actuators/state"][frame].3);
    assert_eq!(state["name"][0], "jaw");
    assert_close(
        state["torque_nm"][3].as_f64().unwrap(),
        run.actuators[3].torque_nm[frame],
    );
    let log = &m.messages["/events"];
    let levels: BTreeSet<u64> = log
        .iter()
        .map(|(_, _, _, d)| json(d)["level"].as_u64().unwrap())
        .collect();
    assert_eq!(levels, BTreeSet::from([2, 3]));
    let scene = json(&m.messages["/mouth"][frame].3);
    let mouth = &scene["entities"][0];
    assert_eq!(scene["entities"].as_array().unwrap().len(), 1);
    assert_eq!(mouth["id"], "mouth");
    assert_eq!(mouth["frame_id"], "skull");
    assert_eq!(mouth["spheres"].as_array().unwrap().len(), 13);
    let lines = mouth["lines"].as_array().unwrap();
    assert_eq!(
        lines.len(),
        5,
        "jaw, upper lip, lower lip, cables, four-bar"
    );
    let upper: Vec<[f64; 3]> = lines[1]["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| ["x", "y", "z"].map(|k| p[k].as_f64().unwrap()))
        .collect();
    let expected_upper = &run.mouth.upper_lip(&run.mouth.frames[frame]);
    assert_eq!(upper.len(), expected_upper.len());
    for (got, want) in upper.iter().zip(expected_upper) {
        for (g, w) in got.iter().zip(want) {
            assert!((g - f64::from(*w)).abs() <= 0.5e-5 + 1e-9, "{g} vs {w}");
        }
    }
    // The jaw: its outline in the jaw frame, placed by the line's pose where the jaw is.
    let jaw = &lines[0];
    let position = &jaw["pose"]["position"];
    let orientation = &jaw["pose"]["orientation"];
    let pose = RigidTransform {
        translation_m: ["x", "y", "z"].map(|k| position[k].as_f64().unwrap() as f32),
        rotation_xyzw: ["x", "y", "z", "w"].map(|k| orientation[k].as_f64().unwrap() as f32),
    };
    let outline = jaw["points"].as_array().unwrap();
    let world = synthetic::jaw_outline_world(&run, frame);
    assert_eq!(outline.len(), world.len());
    for (p, w) in outline.iter().zip(&world) {
        let placed = pose.apply(["x", "y", "z"].map(|k| p[k].as_f64().unwrap() as f32));
        for (a, b) in placed.iter().zip(w) {
            // Points and position each rounded to 10 µm.
            assert!((a - b).abs() < 3e-5, "{placed:?} vs {w:?}");
        }
    }
    let cables = &lines[3];
    assert_eq!(cables["type"], 2);
    assert_eq!(cables["points"].as_array().unwrap().len(), 26);
    assert_eq!(cables["colors"].as_array().unwrap().len(), 26);
    let skull = json(&m.messages["/mouth/skull"][0].3);
    assert_eq!(skull["entities"][0]["id"], "skull");
    assert_eq!(
        skull["entities"][0]["lines"][0]["points"]
            .as_array()
            .unwrap()
            .len(),
        run.mouth.skull_outline_m.len()
    );
    let metrics = json(&m.messages["/metrics"][0].3);
    assert_close(
        metrics["generated"]["channels"]["jawOpen"]["pcc"]
            .as_f64()
            .unwrap(),
        run.metrics.generated.channels[3].1.pcc,
    );
}

#[test]
fn foxglove_schemas_declare_the_published_fields() {
    let log = schemas::foxglove_log();
    let required: Vec<&str> = log["required"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(
        required,
        ["timestamp", "level", "message", "name", "file", "line"]
    );
    let scene = schemas::foxglove_scene_update();
    let entity = &scene["properties"]["entities"]["items"];
    let required: Vec<&str> = entity["required"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(
        required,
        [
            "timestamp",
            "frame_id",
            "id",
            "lifetime",
            "frame_locked",
            "metadata",
            "arrows",
            "cubes",
            "spheres",
            "cylinders",
            "lines",
            "triangles",
            "texts",
            "models"
        ]
    );
    let line = &entity["properties"]["lines"]["items"];
    assert_eq!(line["title"], "foxglove.LinePrimitive");
    let kinds: Vec<(&str, u64)> = line["properties"]["type"]["oneOf"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| (o["title"].as_str().unwrap(), o["const"].as_u64().unwrap()))
        .collect();
    assert_eq!(
        kinds,
        [("LINE_STRIP", 0), ("LINE_LOOP", 1), ("LINE_LIST", 2)]
    );
    // An invalid message is caught by the checker (so the checks above can fail).
    let bad = serde_json::json!({"timestamp": {"sec": 0, "nsec": 0}, "level": 9, "message": "",
        "name": "", "file": "", "line": 0});
    assert!(validate_json(&log, &bad, "log").is_err());
}

#[test]
fn mcap_without_capture_or_simulation_leaves_those_topics_out() {
    let run = synthetic::run(2.0);
    let dir = scratch("mcap-generated-only");
    let path = dir.join(MCAP_FILE);
    mcap_json::write(&path, &run.generated_only()).unwrap();
    let m = read_mcap(&path);
    let topics: Vec<&str> = m.channels.keys().map(String::as_str).collect();
    assert_eq!(topics, ["/audio/rms", "/events", "/lip/generated"]);
}

// --- ROS 2 MCAP ---------------------------------------------------------------------------

#[test]
fn ros2_mcap_round_trips_joint_states_in_cdr() {
    let run = synthetic::run(5.0);
    let dir = scratch("ros2");
    let path = dir.join(ROS2_MCAP_FILE);
    ros2::write(&path, &run.record()).unwrap();
    let m = read_mcap(&path);
    assert_eq!(m.profile, "ros2");
    let frames = run.actuator_times_s.len();
    for topic in [ros2::COMMANDS_TOPIC, ros2::STATES_TOPIC] {
        let (name, encoding, data, message_encoding, metadata) = &m.channels[topic];
        assert_eq!(name, "sensor_msgs/msg/JointState");
        assert_eq!(encoding, "ros2msg");
        assert_eq!(message_encoding, "cdr");
        let definition = std::str::from_utf8(data).unwrap();
        assert_eq!(definition, schemas::JOINT_STATE_DEFINITION);
        assert!(metadata["offered_qos_profiles"].contains("reliability: 1"));
        assert_eq!(m.messages[topic].len(), frames);
        assert_eq!(m.stats_counts[topic], frames as u64);
    }
    let names: Vec<String> = run.actuators.iter().map(|a| a.name.clone()).collect();
    let rates: Vec<Vec<f64>> = run
        .actuators
        .iter()
        .map(|a| ros2::rate(&run.actuator_times_s, &a.command_rad))
        .collect();
    for (i, (log_time, _, _, data)) in m.messages[ros2::STATES_TOPIC].iter().enumerate() {
        assert_eq!(&data[..4], &[0, 1, 0, 0], "CDR little-endian encapsulation");
        let msg = ros2::decode(data).unwrap();
        assert_eq!(msg.name, names);
        assert_eq!(
            i64::from(msg.header.stamp.sec) * 1_000_000_000 + i64::from(msg.header.stamp.nanosec),
            *log_time as i64
        );
        let column = |f: fn(&ActuatorSeries) -> &Vec<f64>| -> Vec<f64> {
            run.actuators.iter().map(|a| f(a)[i]).collect()
        };
        assert_eq!(msg.position, column(|a| &a.position_rad));
        assert_eq!(msg.velocity, column(|a| &a.velocity_rad_s));
        assert_eq!(msg.effort, column(|a| &a.torque_nm));
        // Re-encoding gives the same bytes: the writer's encoding is the crate's encoding.
        assert_eq!(&ros2::encode(&msg).unwrap(), data);
    }
    for (i, (_, _, _, data)) in m.messages[ros2::COMMANDS_TOPIC].iter().enumerate() {
        let msg = ros2::decode(data).unwrap();
        let commands: Vec<f64> = run.actuators.iter().map(|a| a.command_rad[i]).collect();
        let command_rates: Vec<f64> = rates.iter().map(|r| r[i]).collect();
        assert_eq!(msg.position, commands);
        assert_eq!(msg.velocity, command_rates);
        assert!(msg.effort.is_empty());
    }
}

#[test]
fn cdr_layout_matches_the_ros2_wire_format() {
    // Hand-assembled bytes of a one-joint JointState, as rmw_fastrtps writes it.
    let msg = ros2::JointState {
        header: ros2::Header {
            stamp: ros2::Time {
                sec: 1,
                nanosec: 500_000_000,
            },
            frame_id: String::new(),
        },
        name: vec!["jaw".to_string()],
        position: vec![0.25],
        velocity: vec![],
        effort: vec![-1.0],
    };
    let mut expected = vec![0, 1, 0, 0]; // encapsulation: CDR_LE
    expected.extend(1i32.to_le_bytes()); // stamp.sec
    expected.extend(500_000_000u32.to_le_bytes()); // stamp.nanosec
    expected.extend(1u32.to_le_bytes()); // frame_id: length 1 (the NUL)
    expected.push(0);
    expected.extend([0, 0, 0]); // pad to 4
    expected.extend(1u32.to_le_bytes()); // name: 1 string
    expected.extend(4u32.to_le_bytes()); // "jaw\0"
    expected.extend(b"jaw\0");
    expected.extend(1u32.to_le_bytes()); // position: 1 double
    expected.extend(0.25f64.to_le_bytes()); // at offset 32: already 8-aligned
    expected.extend(0u32.to_le_bytes()); // velocity: empty
    expected.extend(1u32.to_le_bytes()); // effort: 1 double
    expected.extend((-1.0f64).to_le_bytes()); // at offset 48: aligned, no padding
    // Padding where it is due: with the name "jaws" the string ends at 29 (pad to 32), the
    // position count takes 32..36 and the double moves from 36 to 40.
    let padded = ros2::JointState {
        name: vec!["jaws".to_string()],
        ..msg.clone()
    };
    let bytes = ros2::encode(&padded).unwrap();
    let data = &bytes[4..];
    assert_eq!(&data[24..29], b"jaws\0");
    assert_eq!(&data[29..32], &[0, 0, 0]);
    assert_eq!(&data[32..36], &1u32.to_le_bytes());
    assert_eq!(&data[36..40], &[0, 0, 0, 0]);
    assert_eq!(&data[40..48], &0.25f64.to_le_bytes());
    assert_eq!(ros2::decode(&bytes).unwrap(), padded);
    assert_eq!(ros2::encode(&msg).unwrap(), expected);
    assert_eq!(ros2::decode(&expected).unwrap(), msg);
}

#[test]
fn command_rate_is_a_central_difference() {
    let t = [0.0, 0.5, 1.0, 1.5];
    let v = [0.0, 1.0, 4.0, 9.0];
    assert_eq!(ros2::rate(&t, &v), [2.0, 4.0, 8.0, 10.0]);
    assert_eq!(ros2::rate(&[0.0], &[3.0]), [0.0]);
    assert!(ros2::rate(&[], &[]).is_empty());
}

// --- write_all, atomicity, determinism, validation ----------------------------------------

#[test]
fn write_all_writes_three_complete_files_and_no_temporaries() {
    let run = synthetic::run(3.0);
    let root = scratch("write-all");
    let dir = root.join("nested/out");
    let written = write_all(&dir, &run.record()).unwrap();
    assert_eq!(written.rrd, dir.join(RRD_FILE));
    assert_eq!(written.mcap, dir.join(MCAP_FILE));
    assert_eq!(written.ros2_mcap, Some(dir.join(ROS2_MCAP_FILE)));
    rrd::check_footer(&written.rrd).unwrap();
    for path in [&written.mcap, &dir.join(ROS2_MCAP_FILE)] {
        mcap::read::footer(&fs::read(path).unwrap()).unwrap();
    }
    assert!(temporaries(&dir).is_empty());

    // Without actuators there is nothing to replay: no ROS 2 bag.
    let dir = scratch("write-all-generated");
    let written = write_all(&dir, &run.generated_only()).unwrap();
    assert_eq!(written.ros2_mcap, None);
    assert!(!dir.join(ROS2_MCAP_FILE).exists());
}

#[test]
fn mcap_files_are_byte_identical_for_the_same_run() {
    let run = synthetic::run(4.0);
    let (a, b) = (scratch("determinism-a"), scratch("determinism-b"));
    write_all(&a, &run.record()).unwrap();
    write_all(&b, &run.record()).unwrap();
    for file in [MCAP_FILE, ROS2_MCAP_FILE] {
        assert_eq!(
            fs::read(a.join(file)).unwrap(),
            fs::read(b.join(file)).unwrap(),
            "{file}"
        );
    }
    // The .rrd carries random store ids and wall-clock row ids: compare its content instead.
    let (ra, rb) = (read_rrd(&a.join(RRD_FILE)), read_rrd(&b.join(RRD_FILE)));
    assert_eq!(ra.rows, rb.rows);
    assert_eq!(ra.scalars, rb.scalars);
    assert_eq!(ra.times_ns, rb.times_ns);
    assert_eq!(ra.events, rb.events);
}

#[test]
fn a_failing_writer_leaves_the_existing_file_and_no_temporary() {
    let dir = scratch("atomic");
    let path = dir.join("out.bin");
    fs::write(&path, b"complete").unwrap();
    let result = crate::io::replace(&path, |tmp| {
        fs::write(tmp, b"partial").unwrap();
        Err(input("test", "interrupted".to_string()))
    });
    assert!(result.is_err());
    assert_eq!(fs::read(&path).unwrap(), b"complete");
    assert!(temporaries(&dir).is_empty());
    crate::io::replace(&path, |tmp| {
        fs::write(tmp, b"replaced").unwrap();
        Ok::<(), RecordError>(())
    })
    .unwrap();
    assert_eq!(fs::read(&path).unwrap(), b"replaced");
}

#[test]
fn each_writer_fails_cleanly_when_its_file_cannot_be_replaced() {
    // A directory in the way makes the final rename fail after the whole file was written:
    // the error names the file, the obstacle is untouched and the temporary is gone.
    let run = synthetic::run(1.0);
    type Writer = fn(&Path, &RunRecord<'_>) -> Result<(), RecordError>;
    let writers: [(&str, Writer); 3] = [
        (RRD_FILE, rrd::write),
        (MCAP_FILE, mcap_json::write),
        (ROS2_MCAP_FILE, ros2::write),
    ];
    for (file, write) in writers {
        let dir = scratch(&format!("obstacle-{file}"));
        let obstacle = dir.join(file);
        fs::create_dir_all(obstacle.join("keep")).unwrap();
        let err = write(&obstacle, &run.record()).unwrap_err();
        let message = err.to_string();
        assert!(message.contains(file), "{message}");
        assert!(obstacle.join("keep").is_dir());
        assert!(temporaries(&dir).is_empty(), "{:?}", temporaries(&dir));
    }
    // write_all stops at the first failure and says which file.
    let dir = scratch("obstacle-all");
    fs::create_dir_all(dir.join(MCAP_FILE).join("keep")).unwrap();
    let err = write_all(&dir, &run.record()).unwrap_err();
    assert!(err.to_string().contains(MCAP_FILE), "{err}");
    assert!(temporaries(&dir).is_empty());
}

#[test]
fn bad_input_is_rejected_before_anything_is_written() {
    let run = synthetic::run(1.0);
    let check = |record: RunRecord<'_>, expected: &str| {
        let dir = scratch("bad-input");
        let err = write_all(&dir, &record).unwrap_err();
        assert!(
            err.to_string().contains(expected),
            "{err} lacks {expected:?}"
        );
        assert_eq!(fs::read_dir(&*dir).unwrap().count(), 0);
    };

    // A lip contour or a cable naming an anchor the mouth does not have.
    let mut contour = run.mouth.clone();
    contour.upper_contour.push(99);
    check(
        RunRecord {
            mouth: Some(&contour),
            ..run.record()
        },
        "upper lip contour: anchor 99 of 13",
    );
    let mut cable = run.mouth.clone();
    cable.cables[0].anchor = 13;
    check(
        RunRecord {
            mouth: Some(&cable),
            ..run.record()
        },
        "anchor 13 of 13",
    );
    // A cable whose routing point in the frames is not its static one placed by its body (the
    // `.rrd` draws it from the static one): a skull-routed cable that moves, and a jaw-routed
    // cable said to be on the skull.
    let mut moved = run.mouth.clone();
    moved.frames[7].cables[0].routing_m[2] += 1e-4;
    check(
        RunRecord {
            mouth: Some(&moved),
            ..run.record()
        },
        "mouth frame 7 cable \"cable_corner_left\": routing point",
    );
    let mut body = run.mouth.clone();
    let jaw_cable = body
        .cables
        .iter()
        .position(|c| c.routing_body == RoutingBody::Jaw)
        .unwrap();
    body.cables[jaw_cable].routing_body = RoutingBody::Skull;
    check(
        RunRecord {
            mouth: Some(&body),
            ..run.record()
        },
        "from its static routing point placed by the skull",
    );

    let mut short = run.actuators.clone();
    short[2].torque_nm.pop();
    check(
        RunRecord {
            actuators: ActuatorTrack {
                times_s: &run.actuator_times_s,
                series: &short,
            },
            ..run.record()
        },
        "actuators/upper_lip_raise_left/torque_nm",
    );

    let mut negative = run.energy_times_s.clone();
    negative[0] = -0.1;
    check(
        RunRecord {
            energy: Some(Series {
                times_s: &negative,
                values: &run.energy,
            }),
            ..run.record()
        },
        "energy: time -0.1 s at index 0",
    );

    let mut backwards = run.actuator_times_s.clone();
    backwards.swap(3, 4);
    check(
        RunRecord {
            actuators: ActuatorTrack {
                times_s: &backwards,
                series: &run.actuators,
            },
            ..run.record()
        },
        "actuator times: time",
    );

    let mut bad_name = run.actuators.clone();
    bad_name[0].name = "jaw/left".to_string();
    check(
        RunRecord {
            actuators: ActuatorTrack {
                times_s: &run.actuator_times_s,
                series: &bad_name,
            },
            ..run.record()
        },
        "actuator \"jaw/left\"",
    );

    let mut mouth = run.mouth.clone();
    mouth.frames[5].cables.pop();
    check(
        RunRecord {
            mouth: Some(&mouth),
            ..run.record()
        },
        "mouth frame 5 cables: 12 values where 13 were expected",
    );

    let mut nan_rate = run.generated.clone();
    nan_rate.frame_rate_hz = f64::NAN;
    check(
        RunRecord {
            generated: &nan_rate,
            ..run.record()
        },
        "generated: frame rate NaN Hz",
    );
}

#[test]
fn events_are_in_time_order_with_pinyin_and_limits() {
    let run = synthetic::run(30.0);
    let events = events(&run.record());
    assert_eq!(events.len(), run.syllables.len() + run.episodes.len());
    assert!(events.windows(2).all(|w| w[0].time_s <= w[1].time_s));
    let warnings: Vec<&str> = events
        .iter()
        .filter(|e| e.warning)
        .map(|e| e.text.as_str())
        .collect();
    assert_eq!(
        warnings,
        [
            "saturation: jaw: torque limit 2.100–2.250 s (0.150 s), peak 0.510 N·m",
            "saturation: jaw: speed limit 7.400–7.450 s (0.050 s), peak 10.200 rad/s",
            "saturation: cable_upper_3: cable slack limit 11.000–11.300 s (0.300 s), peak 0.001 m",
            "saturation: corner_pull_left: command clamp limit 19.500–19.600 s (0.100 s), peak 1.900 (command units)",
        ]
    );
}

#[test]
fn the_synthetic_run_has_the_size_of_a_real_one() {
    let run: SyntheticRun = synthetic::run(30.0);
    assert_eq!(run.generated.len(), 1801);
    assert_eq!(run.actuators.len(), 14);
    assert_eq!(run.mouth.anchor_names.len(), 13);
    assert_eq!(run.mouth.cables.len(), 13);
    assert!(
        (130..=140).contains(&run.syllables.len()),
        "{}",
        run.syllables.len()
    );
    assert!(
        run.mouth
            .frames
            .iter()
            .any(|f| f.cables.iter().any(|c| c.slack))
    );
}

#[test]
fn mcap_summary_lists_schemas_and_channels_in_id_order_under_a_valid_crc() {
    let run = synthetic::run(2.0);
    let dir = scratch("mcap-summary");
    write_all(&dir, &run.record()).unwrap();
    for file in [MCAP_FILE, ROS2_MCAP_FILE] {
        let bytes = fs::read(dir.join(file)).unwrap();
        let footer = mcap::read::footer(&bytes).unwrap();
        let crc_at = bytes.len() - 8 - 4;
        let covered = &bytes[footer.summary_start as usize..crc_at];
        assert_eq!(crc32fast::hash(covered), footer.summary_crc, "{file}");
        let (mut schema_ids, mut channel_ids, mut in_summary) = (vec![], vec![], false);
        for record in mcap::read::LinearReader::new(&bytes).unwrap() {
            match record.unwrap() {
                mcap::records::Record::DataEnd(_) => in_summary = true,
                mcap::records::Record::Schema { header, .. } if in_summary => {
                    schema_ids.push(header.id)
                }
                mcap::records::Record::Channel(c) if in_summary => channel_ids.push(c.id),
                _ => {}
            }
        }
        assert!(!channel_ids.is_empty(), "{file}");
        assert!(
            schema_ids.windows(2).all(|w| w[0] < w[1]),
            "{file}: {schema_ids:?}"
        );
        assert!(
            channel_ids.windows(2).all(|w| w[0] < w[1]),
            "{file}: {channel_ids:?}"
        );
    }
}

#[test]
fn concurrent_writers_of_one_file_use_separate_temporaries() {
    let dir = scratch("concurrent");
    let path = dir.join("out.bin");
    let handles: Vec<_> = (0..4u8)
        .map(|k| {
            let path = path.clone();
            std::thread::spawn(move || {
                crate::io::replace(&path, |tmp| {
                    fs::write(tmp, vec![k; 100_000]).unwrap();
                    Ok::<(), RecordError>(())
                })
            })
        })
        .collect();
    for h in handles {
        h.join().unwrap().unwrap();
    }
    let bytes = fs::read(&path).unwrap();
    assert_eq!(bytes.len(), 100_000);
    assert!(
        bytes.iter().all(|&b| b == bytes[0]),
        "one writer's complete file"
    );
    assert!(temporaries(&dir).is_empty());
}

/// Mouth frames made on demand (as a real run's are, from the twin's) record exactly what the
/// same frames held do: the MCAP files are byte-identical and the Rerun file has the same mouth.
#[test]
fn made_mouth_frames_record_as_held_ones_do() {
    let run = synthetic::run(3.0);
    let held = run.mouth.clone();
    let frames = held.frames.clone();
    let made = MouthAnimation {
        frames: Vec::new(),
        made: Some((
            frames.len(),
            std::sync::Arc::new(move |i| frames[i].clone()),
        )),
        ..held.clone()
    };
    let dir = scratch("made-mouth");
    let write = |name: &str, mouth: &MouthAnimation<'_>| {
        let path = dir.join(name);
        mcap_json::write_unchecked(
            &path,
            &RunRecord {
                mouth: Some(mouth),
                ..run.record()
            },
        )
        .unwrap();
        fs::read(path).unwrap()
    };
    assert_eq!(write("held.mcap", &held), write("made.mcap", &made));
    assert_eq!(made.frame_count(), held.frames.len());
    assert!(made.frame(held.frames.len()).is_none());
    assert!(made.each_frame().zip(&held.frames).all(|(a, b)| *a == *b));
}
