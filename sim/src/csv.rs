//! CSV renderings of a run, into any [`std::fmt::Write`] row by row (`write_*`: the caller
//! streams them into a file, an hour's `actuators.csv` being over 600 MB) or as strings: one
//! row per frame (`commands.csv`), one row per actuator per frame (`actuators.csv`) and one
//! row per cable per frame (`cables.csv`). Numbers are shortest round-trip decimals in the
//! layout of Rust's `Display` ([`lipcore::number`], five times faster), so the files are
//! deterministic and lossless; flags are `0`/`1`.

use std::fmt::{self, Write};

use lipcore::number::write_f64;

use crate::report::{Limit, LimitMap, Subject};
use crate::run::{FrameCommand, SimRun};

/// `commands.csv`: `time_s` then, per actuator, `<name>` (normalised command in [0, 1], after
/// the clamp), `<name>_rad` (the commanded angle) and `<name>_clamped` (1 when the retargeting
/// clamped it).
pub fn commands_csv(run: &SimRun) -> String {
    in_string(|out| write_commands_csv(run, out))
}

/// [`commands_csv`] into `out`; fails only when `out` does.
pub fn write_commands_csv(run: &SimRun, out: &mut impl Write) -> fmt::Result {
    let names = &run.static_geometry.actuator_names;
    out.write_str("time_s")?;
    for n in names {
        write!(out, ",{n},{n}_rad,{n}_clamped")?;
    }
    out.write_char('\n')?;
    for (i, frame) in run.frames.iter().enumerate() {
        write_f64(out, frame.time_s)?;
        for (k, a) in frame.actuators.iter().enumerate() {
            let c = command(run, i, k);
            for v in [c.command, c.command_rad] {
                out.write_char(',')?;
                write_f64(out, v)?;
            }
            out.write_str(if a.flags[Limit::CommandClamp] {
                ",1"
            } else {
                ",0"
            })?;
        }
        out.write_char('\n')?;
    }
    Ok(())
}

/// Actuator `k`'s command at frame `i` (a run has one per frame and actuator; NaN, drawn as
/// such, would be a simulator bug rather than a plausible 0).
fn command(run: &SimRun, i: usize, k: usize) -> FrameCommand {
    run.frame_command(i, k).unwrap_or(FrameCommand {
        command: f64::NAN,
        command_unclamped: f64::NAN,
        command_rad: f64::NAN,
    })
}

/// What `write` writes, as a string (writing into a `String` cannot fail).
fn in_string(write: impl FnOnce(&mut String) -> fmt::Result) -> String {
    let mut out = String::new();
    let _ = write(&mut out);
    out
}

/// The header of [`actuators_csv`]: the per-frame quantities, `flags`, then one 0/1 column per
/// actuator flag ([`Limit::key`]).
pub fn actuators_header() -> String {
    let mut header = String::from(
        "time_s,frame,actuator,command,command_rad,delivered_command_rad,position_rad,\
         velocity_rad_s,torque_nm,torque_limit_nm,utilisation,flags",
    );
    for limit in Limit::of(Subject::Actuator) {
        header.push(',');
        header.push_str(limit.key());
    }
    header
}

/// `actuators.csv`: one row per actuator per frame (see [`actuators_header`]); `flags` lists
/// the set flags' [`Limit::tag`]s separated by `|` (`torque|speed|travel|clamp`), empty when
/// none.
pub fn actuators_csv(run: &SimRun) -> String {
    in_string(|out| write_actuators_csv(run, out))
}

/// [`actuators_csv`] into `out`; fails only when `out` does.
pub fn write_actuators_csv(run: &SimRun, out: &mut impl Write) -> fmt::Result {
    let names = &run.static_geometry.actuator_names;
    out.write_str(&actuators_header())?;
    out.write_char('\n')?;
    for (i, frame) in run.frames.iter().enumerate() {
        for (k, (a, name)) in frame.actuators.iter().zip(names).enumerate() {
            let c = command(run, i, k);
            write_f64(out, frame.time_s)?;
            write!(out, ",{i},{name}")?;
            for v in [
                c.command,
                c.command_rad,
                a.delivered_command_rad,
                a.position_rad,
                a.velocity_rad_s,
                a.torque_nm,
                a.torque_limit_nm,
                a.utilisation,
            ] {
                out.write_char(',')?;
                write_f64(out, v)?;
            }
            out.write_char(',')?;
            let set = a
                .flags
                .iter()
                .filter(|(_, set)| **set)
                .map(|(l, _)| l.tag());
            for (j, tag) in set.enumerate() {
                if j > 0 {
                    out.write_char('|')?;
                }
                out.write_str(tag)?;
            }
            push_flags(out, &a.flags)?;
        }
    }
    Ok(())
}

/// `,0`/`,1` per flag of `flags`, then the end of the line.
fn push_flags(out: &mut impl Write, flags: &LimitMap<bool>) -> fmt::Result {
    for (_, set) in flags.iter() {
        out.write_str(if *set { ",1" } else { ",0" })?;
    }
    out.write_char('\n')
}

/// The header of [`cables_csv`]: the per-frame quantities, then one 0/1 column per cable flag
/// ([`Limit::key`]).
pub fn cables_header() -> String {
    let mut header = String::from("time_s,frame,cable,actuator,tension_n,free_length_m,taut");
    for limit in Limit::of(Subject::Cable) {
        header.push(',');
        header.push_str(limit.key());
    }
    header
}

/// `cables.csv`: one row per cable per frame (see [`cables_header`]).
pub fn cables_csv(run: &SimRun) -> String {
    in_string(|out| write_cables_csv(run, out))
}

/// [`cables_csv`] into `out`; fails only when `out` does.
pub fn write_cables_csv(run: &SimRun, out: &mut impl Write) -> fmt::Result {
    let g = &run.static_geometry;
    out.write_str(&cables_header())?;
    out.write_char('\n')?;
    for (i, frame) in run.frames.iter().enumerate() {
        for ((c, name), actuator) in frame
            .cables
            .iter()
            .zip(&g.cable_names)
            .zip(&g.cable_actuators)
        {
            let actuator = g.actuator_names.get(*actuator).map_or("", String::as_str);
            write_f64(out, frame.time_s)?;
            write!(out, ",{i},{name},{actuator},")?;
            write_f64(out, c.tension_n)?;
            out.write_char(',')?;
            write_f64(out, c.free_length_m)?;
            let taut = c.taut(run.report.config.slack_tension_n);
            out.write_str(if taut { ",1" } else { ",0" })?;
            push_flags(out, &c.flags)?;
        }
    }
    Ok(())
}
