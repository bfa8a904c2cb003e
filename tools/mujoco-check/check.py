#!/usr/bin/env python3
"""Cross-check of the lipbench twin against MuJoCo.

For each case directory written by `cargo run -p sim --example mujoco_twin` (model.xml, the
MJCF export; commands.csv, actuators.csv, cables.csv, jaw.csv, sim.json, twin.json from the
twin), replays the same host commands in MuJoCo at the same step with the same servo law and
compares per actuator and cable. Prints one table; exits 1 past the tolerances, 2 on bad input.

The servo law (sim/src/actuator.rs) is computed in Python before every mj_step (what a
mjcb_control callback would do; the `motor` actuators take its torque as ctrl), not with
MuJoCo's `dcmotor`: the twin's loop has a deadband, a conditionally frozen integral, a
torque-speed envelope that drives up to the no-load speed and always brakes at stall, and a
current limit, which `dcmotor` does not model. Hard stops and gearbox friction are MuJoCo's
(joint limits and damping of the export); the host link (rate, latency, zero-order hold,
command lead, frame interpolation) is replayed exactly.

    check.py CASE_DIR... [--hold HOLD_DIR]

Tolerances (issue 14): jaw angle RMS difference <= 2 % of the jaw's travel; servo angle RMS
<= 3 % of each commanded travel; saturation time fractions within 1 percentage point; the same
actuators flagged (a saturation fraction > 1 %); every slack episode > 50 ms found by both;
holding torques within 1 % of m*g*l and of each other.
"""

import csv
import json
import math
import os
import sys
import time

import mujoco
import numpy as np

MIN_FREE_CABLE_LENGTH_M = 0.5e-3
FLAG_FRACTION = 0.01
SLACK_EPISODE_S = 0.05
# A slack episode of one simulator counts as found by the other when the other flags slack
# overlapping it or comes within this of the flag's threshold during it (a threshold event
# compared across two simulators needs a tolerance on the quantity, not only on time).
SLACK_NEAR_M = 0.1e-3

SERVO_FIELDS = [
    "stall_torque_nm", "torque_limit_nm", "no_load_speed_rad_s", "travel_min_rad",
    "travel_max_rad", "command_min_rad", "command_max_rad", "kp_nm_per_rad", "kd_nm_s_per_rad",
    "ki_nm_per_rad_s", "integral_limit_nm", "command_rate_hz", "latency_s", "command_lead_s",
    "deadband_rad",
]
CABLE_FIELDS = ["pulley_radius_m", "max_tension_n", "rest_slack_m", "rest_free_length_m"]


class BadInput(Exception):
    pass


def numeric(model, name):
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if i < 0:
        raise BadInput(f"model.xml: no <numeric name=\"{name}\">")
    return float(model.numeric_data[model.numeric_adr[i]])


def load_model(path):
    """Loads the MJCF and fails on any warning (compiler or first steps)."""
    cwd = os.getcwd()
    path = os.path.abspath(path)  # before entering its directory
    log = os.path.join(os.path.dirname(path), "MUJOCO_LOG.TXT")
    if os.path.exists(log):
        os.remove(log)
    os.chdir(os.path.dirname(path))
    try:
        spec = mujoco.MjSpec.from_file(path)
        model = spec.compile()
    finally:
        os.chdir(cwd)
    data = mujoco.MjData(model)
    for _ in range(10):
        mujoco.mj_step(model, data)
    warnings = [
        mujoco.mjtWarning(i).name for i in range(len(data.warning)) if data.warning[i].number
    ]
    if os.path.exists(log):
        warnings.append(open(log).read().strip())
    return model, warnings


def read_csv(path):
    try:
        with open(path, newline="") as f:
            return list(csv.DictReader(f))
    except OSError as e:
        raise BadInput(f"{path}: {e}")


class Servo:
    """sim::actuator::ServoController, output = motor (MuJoCo has no joint play)."""

    def __init__(self, p, speed_fraction):
        self.p = p
        self.speed_fraction = speed_fraction
        self.integral = 0.0

    def envelope(self, omega, sign):
        p = self.p
        if sign * omega > 0.0:
            e = p["stall_torque_nm"] * max(0.0, 1.0 - abs(omega) / p["no_load_speed_rad_s"])
        else:
            e = p["stall_torque_nm"]
        return min(e, p["torque_limit_nm"])

    def step(self, command, position, omega, dt):
        p = self.p
        error = command - position
        db = p["deadband_rad"]
        e = 0.0 if abs(error) <= db else error - math.copysign(db, error)
        demand = p["kp_nm_per_rad"] * e + self.integral - p["kd_nm_s_per_rad"] * omega
        sign = 1.0 if demand > 0 else (-1.0 if demand < 0 else 0.0)
        limit = self.envelope(omega, sign)
        torque = min(max(demand, -limit), limit)
        saturated = abs(demand) > limit
        if p["ki_nm_per_rad_s"] > 0.0 and not saturated:
            lim = p["integral_limit_nm"]
            self.integral = min(max(self.integral + p["ki_nm_per_rad_s"] * e * dt, -lim), lim)
        speed = abs(omega) >= self.speed_fraction * p["no_load_speed_rad_s"]
        travel = position > p["travel_max_rad"] or position < p["travel_min_rad"]
        return torque, saturated, speed, travel


def episodes(flags, dt, merge_steps, start_s=0.0):
    """Runs of True in `flags` (per step), merged across gaps shorter than merge_steps."""
    out = []
    run_start, last = None, None
    for n, f in enumerate(flags):
        if not f:
            continue
        if run_start is not None and n - last - 1 < merge_steps:
            last = n
            continue
        if run_start is not None:
            out.append((start_s + run_start * dt, start_s + (last + 1) * dt))
        run_start, last = n, n
    if run_start is not None:
        out.append((start_s + run_start * dt, start_s + (last + 1) * dt))
    return out


def simulate(case):
    """Plays the twin's commands of `case` in MuJoCo; returns per-frame and per-step records."""
    model, warnings = load_model(os.path.join(case, "model.xml"))
    twin = json.load(open(os.path.join(case, "twin.json")))
    step_hz = twin["step_hz"]
    dt = 1.0 / step_hz
    if abs(model.opt.timestep - dt) > 1e-12:
        raise BadInput(f"{case}/model.xml: timestep {model.opt.timestep} != the twin's {dt}")
    data = mujoco.MjData(model)
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(model.nu)]
    params = [{f: numeric(model, f"{n}.{f}") for f in SERVO_FIELDS} for n in names]
    servos = [Servo(p, twin["speed_saturation_fraction"]) for p in params]
    joints = [int(model.actuator_trnid[i, 0]) for i in range(model.nu)]
    qadr = [int(model.jnt_qposadr[j]) for j in joints]
    vadr = [int(model.jnt_dofadr[j]) for j in joints]
    gear = [float(model.actuator_gear[i, 0]) for i in range(model.nu)]
    jaw_q = int(model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "jaw_hinge")])

    rows = read_csv(os.path.join(case, "commands.csv"))
    if not rows:
        raise BadInput(f"{case}/commands.csv: no frames")
    times = [float(r["time_s"]) for r in rows]
    frames_rad = np.array([[float(r[f"{n}_rad"]) for n in names] for r in rows])
    frame_count = len(rows)
    fps = (frame_count - 1) / (times[-1] - times[0]) if frame_count > 1 else 60.0
    start = times[0]
    interpolate = twin["interpolate_frames"]

    def signal(t, i):
        x = max((t + params[i]["command_lead_s"] - start) * fps, 0.0)
        k = int(math.floor(x))
        at = lambda j: frames_rad[min(j, frame_count - 1), i]
        if interpolate and k + 1 < frame_count:
            frac = x - k
            return at(k) * (1.0 - frac) + at(k + 1) * frac
        return at(k)

    def sample_time(t, i):
        p = params[i]
        x = (t - start - p["latency_s"]) * p["command_rate_hz"]
        return start + max(math.floor(x + 1e-9), 0.0) / p["command_rate_hz"]

    # Cables.
    cable_rows = read_csv(os.path.join(case, "cables.csv"))
    cable_names, cable_act = [], []
    for r in cable_rows:
        if r["frame"] != "0":
            break
        cable_names.append(r["cable"])
        cable_act.append(names.index(r["actuator"]))
    cables = []
    for c, a in zip(cable_names, cable_act):
        tid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, c)
        sites = [int(model.wrap_objid[model.tendon_adr[tid] + k]) for k in range(2)]
        cables.append({
            "name": c, "tendon": tid, "actuator": a, "anchor_site": sites[0],
            "exit_site": sites[1],
            **{f: numeric(model, f"{c}.{f}") for f in CABLE_FIELDS},
        })

    tendon_to_cable = np.full(model.ntendon, -1)
    for k, c in enumerate(cables):
        tendon_to_cable[c["tendon"]] = k

    def tensions():
        t = np.zeros(len(cables))
        n = data.nefc
        rows = data.efc_type[:n] == mujoco.mjtConstraint.mjCNSTR_LIMIT_TENDON
        ks = tendon_to_cable[data.efc_id[:n][rows]]
        keep = ks >= 0
        np.add.at(t, ks[keep], data.efc_force[:n][rows][keep])
        return t

    def positions():
        return [data.qpos[qadr[i]] * gear[i] for i in range(model.nu)], \
               [data.qvel[vadr[i]] * gear[i] for i in range(model.nu)]

    mj_time = 0.0
    wall0 = time.thread_time()

    def control(delivered):
        pos, vel = positions()
        out = []
        for i in range(model.nu):
            torque, sat, speed, travel = servos[i].step(delivered[i], pos[i], vel[i], dt)
            data.ctrl[i] = torque
            out.append((pos[i], torque, sat, speed, travel))
        return out

    # Settle on the first frame's commands.
    delivered = [signal(start, i) for i in range(model.nu)]
    for _ in range(int(round(twin["settle_s"] * step_hz))):
        control(delivered)
        t0 = time.thread_time()
        mujoco.mj_step(model, data)
        mj_time += time.thread_time() - t0

    duration = (frame_count - 1) / fps
    total = int(round(duration * step_hz)) + 1
    frame_step = lambda i: int(round(i / fps * step_hz))
    flags = np.zeros((total, model.nu, 3), dtype=bool)
    slack = np.zeros((total, len(cables)), dtype=bool)
    rec_pos = np.zeros((frame_count, model.nu))
    rec_torque = np.zeros((frame_count, model.nu))
    rec_jaw = np.zeros(frame_count)
    rec_tension = np.zeros((frame_count, len(cables)))
    rec_excess = np.zeros((frame_count, len(cables)))
    last_excess = np.zeros(len(cables))
    torque_steps = np.zeros((total, model.nu))
    last_tension = np.zeros(len(cables))
    next_frame = 0
    for n in range(total):
        t = start + n / step_hz
        delivered = [signal(sample_time(t, i), i) for i in range(model.nu)]
        due = next_frame < frame_count and frame_step(next_frame) == n
        if due:
            rec_jaw[next_frame] = data.qpos[jaw_q]
            rec_tension[next_frame] = last_tension
            rec_excess[next_frame] = last_excess
        out = control(delivered)
        for i, (p, torque, sat, speed, travel) in enumerate(out):
            flags[n, i] = (sat, speed, travel)
            torque_steps[n, i] = torque
        if due:
            rec_pos[next_frame] = [o[0] for o in out]
            rec_torque[next_frame] = [o[1] for o in out]
            next_frame += 1
        t0 = time.thread_time()
        mujoco.mj_step(model, data)
        mj_time += time.thread_time() - t0
        last_tension = tensions()
        pos, _ = positions()
        for k, c in enumerate(cables):
            free = max(c["rest_free_length_m"] - c["pulley_radius_m"] * pos[c["actuator"]],
                       MIN_FREE_CABLE_LENGTH_M)
            dist = np.linalg.norm(data.site_xpos[c["anchor_site"]] - data.site_xpos[c["exit_site"]])
            excess = free - dist - max(c["rest_slack_m"], 0.0)
            last_excess[k] = excess
            slack[n, k] = excess >= twin["slack_margin_m"]
    wall = time.thread_time() - wall0
    merge = int(round(twin["episode_merge_gap_s"] * step_hz))
    simulated = twin["settle_s"] + duration
    return {
        "names": names, "params": params, "cables": cables, "warnings": warnings,
        "jaw": rec_jaw, "pos": rec_pos, "excess": rec_excess, "torque": rec_torque, "tension": rec_tension,
        "fractions": flags.mean(axis=0),
        "slack_episodes": [episodes(slack[:, k], dt, merge, start) for k in range(len(cables))],
        "slack_fraction": slack.mean(axis=0),
        "mj_step_s_per_s": mj_time / simulated, "mj_total_s_per_s": wall / simulated,
        "twin_s_per_s": twin.get("cpu_s", twin["wall_s"]) / twin["simulated_s"], "twin": twin,
        "jaw_travel": None, "torque_steps": torque_steps,
    }


def twin_records(case, names, cable_names):
    acts = read_csv(os.path.join(case, "actuators.csv"))
    k = len(names)
    pos = np.array([float(r["position_rad"]) for r in acts]).reshape(-1, k)
    torque = np.array([float(r["torque_nm"]) for r in acts]).reshape(-1, k)
    cab = read_csv(os.path.join(case, "cables.csv"))
    tension = np.array([float(r["tension_n"]) for r in cab]).reshape(-1, len(cable_names))
    jaw = np.array([float(r["jaw_angle_rad"]) for r in read_csv(os.path.join(case, "jaw.csv"))])
    excess = np.array([[float(r[c]) for c in cable_names]
                       for r in read_csv(os.path.join(case, "slack.csv"))])
    report = json.load(open(os.path.join(case, "sim.json")))
    return pos, torque, tension, jaw, report, excess


def rms(x):
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else 0.0


def overlaps(a, b):
    return any(s < e2 and s2 < e for (s, e) in [a] for (s2, e2) in b)


def check_case(case, failures):
    mj = simulate(case)
    names, cables = mj["names"], mj["cables"]
    cable_names = [c["name"] for c in cables]
    pos, torque, tension, jaw, report, twin_excess = twin_records(case, names, cable_names)
    frame_times = np.array([float(r["time_s"]) for r in read_csv(os.path.join(case, "jaw.csv"))])
    label = os.path.basename(os.path.normpath(case))
    if mj["warnings"]:
        failures.append(f"{label}: MuJoCo warnings: {mj['warnings']}")
    jaw_model = mujoco.MjSpec.from_file(os.path.join(case, "model.xml"))
    jaw_joint = jaw_model.joint("jaw_hinge")
    jaw_travel = float(jaw_joint.range[1] - jaw_joint.range[0])
    print(f"\n== {label}: {len(jaw)} frames; CPU time per simulated s: twin {mj['twin_s_per_s'] * 1e3:.1f} ms, "
          f"MuJoCo mj_step {mj['mj_step_s_per_s'] * 1e3:.1f} ms (with the Python servo law "
          f"{mj['mj_total_s_per_s'] * 1e3:.1f} ms)")
    dj = mj["jaw"] - jaw
    jaw_rms, jaw_max = rms(dj) / jaw_travel, float(np.max(np.abs(dj))) / jaw_travel
    print(f"jaw angle: RMS {100 * jaw_rms:.2f} %  max {100 * jaw_max:.2f} % of travel "
          f"({jaw_travel:.3f} rad)   [bar RMS <= 2 %]")
    if jaw_rms > 0.02:
        failures.append(f"{label}: jaw angle RMS {100 * jaw_rms:.2f} % > 2 %")
    print(f"{'actuator':<22} {'RMS %':>6} {'max %':>6} | {'τ sat twin':>10} {'MuJoCo':>7} | "
          f"{'ω sat twin':>10} {'MuJoCo':>7} | flagged")
    for i, n in enumerate(names):
        p = mj["params"][i]
        travel = p["command_max_rad"] - p["command_min_rad"]
        d = mj["pos"][:, i] - pos[:, i]
        r, m = rms(d) / travel, float(np.max(np.abs(d))) / travel
        tf = report["actuators"][i]["fractions"]
        mf = mj["fractions"][i]
        twin_flag = max(tf["torque_saturated"], tf["speed_saturated"], tf["travel_limit"]) > FLAG_FRACTION
        mj_flag = max(mf) > FLAG_FRACTION
        print(f"{n:<22} {100 * r:6.2f} {100 * m:6.2f} | {100 * tf['torque_saturated']:9.2f}% "
              f"{100 * mf[0]:6.2f}% | {100 * tf['speed_saturated']:9.2f}% {100 * mf[1]:6.2f}% | "
              f"{'twin ' if twin_flag else ''}{'MuJoCo' if mj_flag else ''}")
        if r > 0.03:
            failures.append(f"{label}: {n}: servo angle RMS {100 * r:.2f} % > 3 %")
        for k, (what, tv) in enumerate([("torque", tf["torque_saturated"]),
                                        ("speed", tf["speed_saturated"]),
                                        ("travel", tf["travel_limit"])]):
            if abs(tv - mf[k]) > 0.01:
                failures.append(f"{label}: {n}: {what} saturation {100 * tv:.2f} % (twin) vs "
                                f"{100 * mf[k]:.2f} % (MuJoCo)")
        if twin_flag != mj_flag:
            failures.append(f"{label}: {n}: flagged by {'the twin' if twin_flag else 'MuJoCo'} only")
    print(f"{'cable':<22} {'ΔT RMS N':>8} {'mean T twin':>11} {'MuJoCo':>7} | {'slack twin':>10} "
          f"{'MuJoCo':>7} | episodes > 50 ms (twin / MuJoCo)")
    found = [0, 0]
    for k, c in enumerate(cable_names):
        rc = report["cables"][k]
        d = mj["tension"][:, k] - tension[:, k]
        twin_eps = [(e["start_s"], e["end_s"]) for e in rc["episodes"]["slack"]]
        mj_eps = mj["slack_episodes"][k]
        long_twin = [e for e in twin_eps if e[1] - e[0] > SLACK_EPISODE_S]
        long_mj = [e for e in mj_eps if e[1] - e[0] > SLACK_EPISODE_S]
        print(f"{c:<22} {rms(d):8.3f} {np.mean(tension[:, k]):11.3f} {np.mean(mj['tension'][:, k]):7.3f} | "
              f"{100 * rc['fractions']['slack']:9.2f}% {100 * mj['slack_fraction'][k]:6.2f}% | "
              f"{len(long_twin)} / {len(long_mj)}")
        margin = mj["twin"]["slack_margin_m"]

        def near(e, excess):
            # The other simulator came within SLACK_NEAR_M of the slack threshold during e.
            inside = (frame_times >= e[0] - 0.02) & (frame_times <= e[1] + 0.02)
            return inside.any() and float(np.max(excess[inside, k])) >= margin - SLACK_NEAR_M

        for e in long_twin:
            if overlaps(e, mj_eps):
                found[0] += 1
            elif near(e, mj["excess"]):
                found[1] += 1
            else:
                failures.append(f"{label}: {c}: twin slack {e[0]:.3f}–{e[1]:.3f} s not in MuJoCo")
        for e in long_mj:
            if overlaps(e, twin_eps):
                found[0] += 1
            elif near(e, twin_excess):
                found[1] += 1
            else:
                failures.append(f"{label}: {c}: MuJoCo slack {e[0]:.3f}–{e[1]:.3f} s not in the twin")
    print(f"slack episodes > 50 ms: {found[0]} found by both, {found[1]} where the other came "
          f"within {SLACK_NEAR_M * 1e3:.1f} mm of the {margin * 1e3:.1f} mm threshold, "
          f"{sum(1 for f in failures if 'slack' in f and f.startswith(label))} missed")
    return mj


def check_hold(hold_dir, failures):
    cases = json.load(open(os.path.join(hold_dir, "cases.json")))
    print(f"\n== static hold ({hold_dir}): holding torque of the jaw servo, mean of the last 0.5 s")
    table = np.array([[float(r["servo_rad"]), float(r["jaw_rad"])]
                      for r in read_csv(os.path.join(hold_dir, "fourbar.csv"))])
    print(f"{'command':<8} {'servo rad':>9} {'m·g·l N·m':>10} {'twin':>9} {'err %':>6} "
          f"{'MuJoCo':>9} {'err %':>6} {'twin-MJ %':>9} | jaw − sim::fourbar(servo), mrad: twin, MuJoCo")
    for name in cases:
        case = os.path.join(hold_dir, name)
        mj = simulate(case)
        twin = mj["twin"]
        mgl = twin["mgl_torque_nm"]
        mj_torque = float(np.mean(mj["torque"][-30:, 0]))
        e_twin = abs(twin["hold_torque_nm"] - mgl) / abs(mgl)
        e_mj = abs(mj_torque - mgl) / abs(mgl)
        e_both = abs(twin["hold_torque_nm"] - mj_torque) / abs(mgl)
        jaw_csv = read_csv(os.path.join(case, "jaw.csv"))
        acts = read_csv(os.path.join(case, "actuators.csv"))
        kin = lambda servo: float(np.interp(servo, table[:, 0], table[:, 1]))
        twin_kin = float(jaw_csv[-1]["jaw_angle_rad"]) - kin(float(acts[-1]["position_rad"]))
        mj_kin = float(mj["jaw"][-1]) - kin(float(mj["pos"][-1, 0]))
        print(f"{name:<8} {twin['hold_servo_rad']:9.4f} {mgl:10.5f} {twin['hold_torque_nm']:9.5f} "
              f"{100 * e_twin:6.2f} {mj_torque:9.5f} {100 * e_mj:6.2f} {100 * e_both:9.2f} | {1e3 * twin_kin:+.3f} {1e3 * mj_kin:+.3f}")
        if mj["warnings"]:
            failures.append(f"hold {name}: MuJoCo warnings: {mj['warnings']}")
        if abs(mj_kin) > 1e-3:
            failures.append(f"hold {name}: MuJoCo's jaw is {1e3 * mj_kin:.2f} mrad off sim::fourbar")
        for what, e in [("twin vs m·g·l", e_twin), ("MuJoCo vs m·g·l", e_mj), ("twin vs MuJoCo", e_both)]:
            if e > 0.01:
                failures.append(f"hold {name}: {what}: {100 * e:.2f} % > 1 %")


def main(argv):
    cases, hold = [], None
    it = iter(argv)
    for a in it:
        if a == "--hold":
            hold = next(it, None)
        else:
            cases.append(a)
    print(f"MuJoCo {mujoco.__version__}; servo law in Python before each mj_step (no dcmotor)")
    failures = []
    try:
        for c in cases:
            check_case(c, failures)
        if hold:
            check_hold(hold, failures)
    except BadInput as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if failures:
        print("\nFAILED:")
        for f in failures:
            print(f"  {f}")
        return 1
    print("\nall within tolerances")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
