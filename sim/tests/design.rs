//! head14's retargeting map is what its design file derives on the twin (`sim::design`), and the
//! derived map holds every viseme of the library without antagonists fighting or cables losing
//! their anchors.

mod common;

use lipcore::generate::GenerationConfig;
use lipcore::library::VisemeLibrary;
use sim::design::{self, Design, DesignSpec, Envelope};
use sim::model::{EMBEDDED_DEFAULT_TOML, HeadModel};

const DESIGN_NAME: &str = "models/head14.design.toml";
const DESIGN_TOML: &str = include_str!("../../models/head14.design.toml");
const REDERIVE: &str = "rerun `lipbench model design models/head14.design.toml --out \
                        models/head14.toml` and commit models/head14.toml";

fn gain_max() -> f64 {
    GenerationConfig::default().energy.gain_max
}

fn derived() -> Design {
    let spec = DesignSpec::from_toml_str(DESIGN_NAME, DESIGN_TOML).unwrap();
    let envelope = Envelope::of_library(&VisemeLibrary::embedded().unwrap(), gain_max());
    design::derive(&common::head14(), &spec, &envelope, DESIGN_NAME).unwrap()
}

#[test]
fn head14_is_what_its_design_derives() {
    let design = derived();
    // The derived numbers written into the committed file give the committed model, up to the
    // written rounding (and the last digit a platform's floating point may move).
    let rewritten = design
        .apply_to_toml("models/head14.toml", EMBEDDED_DEFAULT_TOML)
        .unwrap();
    let fresh = HeadModel::from_toml_str("derived", &rewritten).unwrap();
    let committed = common::head14();
    for (i, (a, b)) in committed
        .actuators()
        .iter()
        .zip(fresh.actuators())
        .enumerate()
    {
        for (what, x, y) in [
            ("command_min_rad", a.command_min_rad, b.command_min_rad),
            ("command_max_rad", a.command_max_rad, b.command_max_rad),
            ("travel_min_rad", a.travel_min_rad, b.travel_min_rad),
            ("travel_max_rad", a.travel_max_rad, b.travel_max_rad),
            ("command_lead_s", a.command_lead_s, b.command_lead_s),
        ] {
            assert!(
                (x - y).abs() <= 2e-3,
                "{}: {what} is {x}, the design gives {y}: {REDERIVE}",
                a.name
            );
        }
        let (wa, wb) = (&committed.retargeting().w()[i], &fresh.retargeting().w()[i]);
        for (c, (x, y)) in wa.iter().zip(wb).enumerate() {
            assert!(
                (x - y).abs() <= 1e-3,
                "{}: W column {c} is {x}, the design gives {y}: {REDERIVE}",
                a.name
            );
        }
        let (ba, bb) = (
            committed.retargeting().offset()[i],
            fresh.retargeting().offset()[i],
        );
        assert!(
            (ba - bb).abs() <= 1e-3,
            "{}: offset {ba} vs {bb}: {REDERIVE}",
            a.name
        );
    }
    // Rest (0 rad) is the neutral face's command, inside every range.
    for d in &design.actuators {
        let b = d.offset();
        assert!((0.0..1.0).contains(&b), "{}: offset {b}", d.name);
    }
}

#[test]
fn the_library_fits_the_command_ranges_without_a_clamp() {
    // Every frame of every viseme, at the largest energy gain, retargets inside [0, 1].
    let model = common::head14();
    let library = VisemeLibrary::embedded().unwrap();
    let rest = library.rest();
    for v in library.visemes() {
        for (f, frame) in v.frames().iter().enumerate() {
            let pose = design::gained(&rest, frame, gain_max());
            let c = model.retargeting().apply(&pose);
            assert!(
                !c.clamped.iter().any(|&x| x),
                "{:?} frame {f}: clamped {:?}",
                v.id(),
                c.unclamped
            );
        }
    }
}

#[test]
fn the_library_peaks_hold_without_fighting_or_losing_an_anchor() {
    // Each viseme's peak at the largest gain, held: followers and prime movers agree to first
    // order, so no antagonist pulls against another beyond a few newtons (the cables take 8 N)
    // and no cable lets go of its anchor by more than a millimetre.
    let model = common::head14();
    let library = VisemeLibrary::embedded().unwrap();
    let rest = library.rest();
    for v in library.visemes() {
        let pose = design::gained(&rest, &v.peak(), gain_max());
        let check = design::check_pose(&model, &pose, 1.0, 0.3).unwrap();
        println!("{:?}: {check:?}", v.id());
        assert!(check.max_tension_n.0 < 3.0, "{:?}: {check:?}", v.id());
        assert!(check.max_slack_m.0 < 1e-3, "{:?}: {check:?}", v.id());
    }
}
