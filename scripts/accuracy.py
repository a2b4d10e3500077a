#!/usr/bin/python3
"""Accuracy of gaitd-offline on three real recordings (../shared/data/README.md).

Usage:
    /usr/bin/python3 scripts/accuracy.py [--gaitd-offline PATH] [--json FILE] [--plots DIR]
                                         [--check LIMITS.json] [--keep DIR] [-- GAITD ARGS...]
    e.g. /usr/bin/python3 scripts/accuracy.py --check tests/accuracy/limits.json -- --cycles 2

Every recording is run with only the unit / rate flags it needs; arguments after "--" (the
estimator settings) are passed to every run alike. The binary is copied into the work folder
once, so all runs use the same build even while it is being rebuilt. Markdown on stdout.

1. gaitmap (gaitmap/, 2 x 20 m walk with a turn, both feet, motion capture). Per foot:
   gaitd-offline --input FOOT.csv --gyro-unit deg/s --accel-unit m/s2 --rate 204.8 --strides S
   Matching: a reference stride runs from one mid-stance to the next (IMU samples at
   204.8 Hz); a gaitd stride from one foot-flat onset (t_start_s) to the next (t_end_s). A
   reference border's distance to a gaitd border is its distance to that border's foot-flat
   interval ([t_start_s, t_heel_off_s] at the start; [t_end_s, heel-off of the following
   stride] at the end; 0 inside). Every pair whose distances are both <= --tolerance is a
   candidate; pairs are taken one-to-one, smallest larger-of-the-two distance first.
   Extra strides: estimated strides matched to none. "During walking" when the stride's
   motion (t_heel_off_s, t_end_s) overlaps the walking span of that foot (first reference
   start to last reference end), else "outside" (standing before/after; not errors).
   Turning: |heading change| > --turn-deg (20 deg) over the reference stride, the heading
   being the direction of the horizontal heel->toe marker vector (L_FCC->L_TOE,
   R_FCC->R_TOE) at the stride's start and end. Mocap (100 Hz) and IMU (204.8 Hz) are
   taken as synchronised with a common t = 0 (gaitmap's docs say "synchronised", its
   extraction script converts event indices by 204.8/100; both last 38.7 s): mocap row i is
   at i / 100 s, IMU sample k at k / 204.8 s. The lag between the foot's pitch rate from the
   markers and the gyroscope is estimated and printed as a check.
   Error = estimated - reference stride length; mean, SD, MAE, max |error| in cm.

2. x-io loops (xio/short_walk.csv, long_walk.csv): time from "Time (s)", gyro deg/s, accel g:
   gaitd-offline --input F --gyro-unit deg/s --accel-unit g --strides S --trajectory T.csv
   The walk ends where it started. Loop error = |p_xy(last trajectory row) - p_xy(first)|;
   distance walked = sum of the strides' length_m (also: the trajectory's horizontal path
   length); error % = loop error / distance walked; heading change = sum of the strides'
   heading_change_deg (about +-360 deg for one loop).

Options: --json FILE writes the summary figures; --plots DIR writes gaitmap_scatter.png,
gaitmap_bland_altman.png, xio_short_path.png, xio_long_path.png; --check LIMITS.json compares
the summary with limits {"SECTION": {"KEY_min" | "KEY_max" | "abs_KEY_max": number, nested
dicts for nested sections}} and exits 1 listing every violation. Exit status: 0 success,
1 limits violated, 2 bad input, limits file or gaitd-offline failure (one line on stderr),
77 data missing with --skip-missing.
Needs numpy; matplotlib for --plots (Debian python3-numpy, python3-matplotlib).
"""

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import warnings

import numpy as np

PROG = "accuracy.py"
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.normpath(os.path.join(REPO, "..", "shared", "data"))
DEFAULT_BINARIES = [os.path.join(REPO, "build", b, "daemon", "gaitd-offline")
                    for b in ("release", "dev", "ci")]
GAITMAP_RATE_HZ = 204.8
MOCAP_RATE_HZ = 100.0
FEET = ("left_sensor", "right_sensor")
FOOT_SHORT = {"left_sensor": "left", "right_sensor": "right"}
MARKER = {"left_sensor": "L", "right_sensor": "R"}
AXES = ("gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z")
XIO_COLUMNS = ["Time (s)", "Gyroscope X (deg/s)", "Gyroscope Y (deg/s)", "Gyroscope Z (deg/s)",
               "Accelerometer X (g)", "Accelerometer Y (g)", "Accelerometer Z (g)"]
XIO_WALKS = (("xio_short", "short_walk.csv"), ("xio_long", "long_walk.csv"))
ANCHORS = {
    "gaitmap_pipeline_mean_cm": -3.0, "gaitmap_pipeline_sd_cm": 4.0,
    "gaitmap_benchmark_mae_cm": [4.0, 6.1], "rampp_2015_abs_error_cm": 6.26,
    "xio_short_final_error_mm": 82.0, "xio_long_final_error_mm": 421.0,
}


class Failure(Exception):
    """A one-line error: bad input, a failing run, a bad limits file (exit status 2)."""


# ----------------------------------------------------------------------------- set-up

def parse_args(argv):
    p = argparse.ArgumentParser(
        prog=PROG, description=__doc__.split("\n\n")[0],
        epilog='Arguments after "--" are passed to every gaitd-offline run.')
    p.add_argument("--gaitd-offline", dest="binary", default=None,
                   help="the binary (default: the first existing of "
                        + ", ".join(os.path.relpath(b, REPO) for b in DEFAULT_BINARIES) + ")")
    p.add_argument("--gaitmap-dir", default=os.path.join(DATA, "gaitmap"),
                   help="gaitmap files (default: %(default)s)")
    p.add_argument("--xio-dir", default=os.path.join(DATA, "xio"),
                   help="x-io files (default: %(default)s)")
    p.add_argument("--skip-missing", action="store_true",
                   help="exit with status 77 (a skipped test for ctest) when a data folder "
                        "is missing, instead of failing")
    p.add_argument("--tolerance", type=float, default=0.25,
                   help="largest border distance for a match, s (default: %(default)s)")
    p.add_argument("--turn-deg", type=float, default=20.0,
                   help="turning stride: |heading change| above this, deg (default: %(default)s)")
    p.add_argument("--json", metavar="FILE", help="write the summary figures as JSON")
    p.add_argument("--plots", metavar="DIR", help="write the PNG figures into DIR")
    p.add_argument("--check", metavar="LIMITS", help="compare the summary with a limits file")
    p.add_argument("--keep", metavar="DIR", help="keep the work files (CSV, strides) in DIR")
    p.add_argument("--wait", type=float, default=20.0,
                   help="wait up to this long for a missing / relinking binary, s "
                        "(default: %(default)s)")
    own, passthrough = argv, []
    if "--" in argv:
        i = argv.index("--")
        own, passthrough = argv[:i], argv[i + 1:]
    args = p.parse_args(own)
    args.passthrough = passthrough
    return args


def locate_binary(path):
    if path:
        return path if os.path.exists(path) else None
    return next((b for b in DEFAULT_BINARIES if os.path.exists(b)), None)


def snapshot_binary(path, workdir, wait_s):
    """Copy gaitd-offline into workdir (retrying while it is missing or being relinked)."""
    deadline = time.monotonic() + wait_s
    while True:
        src = locate_binary(path)
        why = f"{path or 'build/{release,dev,ci}/daemon/gaitd-offline'}: not found"
        if src:
            dst = os.path.join(workdir, "gaitd-offline")
            try:
                shutil.copy2(src, dst)
                r = subprocess.run([dst, "--help"], capture_output=True, timeout=10)
                if r.returncode == 0:
                    return src, dst
                why = f"{src}: --help exits {r.returncode}"
            except (OSError, subprocess.SubprocessError) as e:
                why = f"{src}: {e}"
        if time.monotonic() > deadline:
            raise Failure(f"{why} (build it, or give --gaitd-offline)")
        time.sleep(1.0)


def read_jsonl(path):
    out = []
    with open(path) as f:
        for n, line in enumerate(f, 1):
            if line.strip():
                try:
                    out.append(json.loads(line))
                except json.JSONDecodeError as e:
                    raise Failure(f"{path}:{n}: not JSON: {e}")
    return out


def run_gaitd(binary, csv_path, args_for_input, passthrough, strides_path, source,
              early_path=None):
    """The strides, the early estimates (with early_path; else none) and the summary line."""
    cmd = [binary, "--input", csv_path] + args_for_input + ["--strides", strides_path]
    if early_path:
        cmd += ["--early", early_path]
    cmd += passthrough
    r = subprocess.run(cmd, capture_output=True, text=True)
    err = r.stderr.strip()
    if r.returncode != 0:
        raise Failure(f"gaitd-offline failed on {source} (converted: {csv_path}; "
                      f"exit {r.returncode}): "
                      + (" | ".join(err.splitlines()) or "no message"))
    summary = [ln for ln in err.splitlines() if ln.strip()]
    return (read_jsonl(strides_path), read_jsonl(early_path) if early_path else [],
            summary[-1] if summary else "")


# ----------------------------------------------------------------------------- reading

def need_file(path):
    if not os.path.isfile(path):
        raise Failure(f"{path}: not found")
    return path


def load_numbers(path, skiprows, allow_empty=False):
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=skiprows, ndmin=2)
    except ValueError as e:
        raise Failure(f"{path}: not a table of numbers: {e}")
    if data.shape[0] == 0 and not allow_empty:
        raise Failure(f"{path}: no data rows")
    return data


def two_header_table(path, wanted):
    """{(name, axis): column} for a CSV with two header rows (name row, axis row)."""
    with open(need_file(path)) as f:
        names = f.readline().strip().split(",")
        axes = f.readline().strip().split(",")
    data = load_numbers(path, 2)
    if data.shape[1] != len(names):
        raise Failure(f"{path}: {data.shape[1]} columns, the header names {len(names)}")
    out = {}
    for key in wanted:
        hits = [i for i, na in enumerate(zip(names, axes)) if na == key]
        if len(hits) != 1:
            raise Failure(f"{path}: no single column {key[0]}/{key[1]} "
                          f"({len(hits)} found)")
        out[key] = data[:, hits[0]]
    out["index"] = data[:, 0]
    return out


def read_reference(path):
    with open(need_file(path)) as f:
        names = f.readline().strip().split(",")
        rows = [ln.strip().split(",") for ln in f if ln.strip()]
    need = ["sensor", "s_id", "start_imu_sample_204.8Hz", "end_imu_sample_204.8Hz",
            "stride_length_m_heel_marker"]
    missing = [n for n in need if n not in names]
    if missing:
        raise Failure(f"{path}: missing columns: {', '.join(missing)}")
    col = {n: i for i, n in enumerate(names)}
    ref = {foot: [] for foot in FEET}
    for n, r in enumerate(rows, 2):
        try:
            foot = r[col["sensor"]]
            if foot not in ref:
                raise Failure(f"{path}:{n}: unknown sensor {foot!r}")
            ref[foot].append({
                "s_id": int(r[col["s_id"]]),
                "start_sample": float(r[col["start_imu_sample_204.8Hz"]]),
                "end_sample": float(r[col["end_imu_sample_204.8Hz"]]),
                "length_m": float(r[col["stride_length_m_heel_marker"]]),
            })
        except (ValueError, IndexError) as e:
            raise Failure(f"{path}:{n}: bad row: {e}")
    for foot in FEET:
        for s in ref[foot]:
            s["start_s"] = s["start_sample"] / GAITMAP_RATE_HZ
            s["end_s"] = s["end_sample"] / GAITMAP_RATE_HZ
    return ref


# ----------------------------------------------------------------------------- statistics

def stats(errors_m):
    """Error statistics in cm (None when there is no stride)."""
    e = np.asarray(errors_m, dtype=float) * 100.0
    if e.size == 0:
        return {"n": 0, "mean_cm": None, "sd_cm": None, "mae_cm": None, "max_abs_cm": None}
    return {"n": int(e.size), "mean_cm": float(e.mean()),
            "sd_cm": float(e.std(ddof=1)) if e.size > 1 else 0.0,
            "mae_cm": float(np.abs(e).mean()), "max_abs_cm": float(np.abs(e).max())}


def fmt(x, spec=".1f", none="—"):
    return none if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec)


def md_table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def wrap_deg(a):
    """Angle in (-180, 180]."""
    return 180.0 - (180.0 - a) % 360.0


# ----------------------------------------------------------------------------- gaitmap

def distance(t, lo, hi):
    """Distance of t to the interval [lo, hi] (0 inside)."""
    return max(lo - t, 0.0, t - hi)


def stance_intervals(strides):
    """Per estimated stride: its start and end foot-flat intervals, s."""
    out = []
    for i, s in enumerate(strides):
        end_hi = s["t_end_s"]
        if i + 1 < len(strides) and abs(strides[i + 1]["t_start_s"] - s["t_end_s"]) < 1e-9:
            end_hi = strides[i + 1]["t_heel_off_s"]
        out.append(((s["t_start_s"], s["t_heel_off_s"]), (s["t_end_s"], end_hi)))
    return out


def match(refs, strides, tolerance):
    """{reference position: estimated position}, closest pairs first, one-to-one."""
    pairs = []
    for i, r in enumerate(refs):
        for j, ((a0, a1), (b0, b1)) in enumerate(stance_intervals(strides)):
            d0 = distance(r["start_s"], a0, a1)
            d1 = distance(r["end_s"], b0, b1)
            if d0 <= tolerance and d1 <= tolerance:
                pairs.append((max(d0, d1), d0 + d1, i, j))
    pairs.sort()
    used_e, out = set(), {}
    for _, _, i, j in pairs:
        if i not in out and j not in used_e:
            used_e.add(j)
            out[i] = j
    return out


def mocap_headings(path, foot):
    """Heel->toe heading (deg) and pitch (rad) per mocap row, from the 100 Hz markers (mm)."""
    m = MARKER[foot]
    cols = two_header_table(path, [(f"{m}_{mk}", a) for mk in ("FCC", "TOE") for a in "xyz"])
    v = np.column_stack([cols[(f"{m}_TOE", a)] - cols[(f"{m}_FCC", a)] for a in "xyz"])
    if not np.all(np.isfinite(v)):
        raise Failure(f"{path}: {m}_FCC/{m}_TOE have missing values")
    heading = np.degrees(np.arctan2(v[:, 1], v[:, 0]))
    pitch = np.arctan2(v[:, 2], np.hypot(v[:, 0], v[:, 1]))
    return heading, pitch


def sync_lag(pitch, gyr_y_dps):
    """Lag (s, IMU time - mocap time of the same motion) maximising the correlation of the
    pitch rates, searched over +-0.2 s; and that correlation. Toe-up rate = -gyr_y (Y left)."""
    t_m = np.arange(pitch.size) / MOCAP_RATE_HZ
    t_i = np.arange(gyr_y_dps.size) / GAITMAP_RATE_HZ
    rate = np.degrees(np.gradient(pitch, 1.0 / MOCAP_RATE_HZ))
    inside = t_m < t_i[-1] - 0.2
    best = (-2.0, 0.0)
    for lag in np.arange(-0.2, 0.2 + 1e-9, 0.0025):
        g = -np.interp(t_m[inside] + lag, t_i, gyr_y_dps)
        best = max(best, (float(np.corrcoef(rate[inside], g)[0, 1]), float(lag)))
    return best[1], best[0]


def evaluate_gaitmap(args, binary, workdir):
    d = args.gaitmap_dir
    imu_path = os.path.join(d, "imu_sample.csv")
    ref_path = os.path.join(d, "derived_mocap_stride_length_per_stride.csv")
    mocap_path = os.path.join(d, "mocap_sample.csv")
    for path in (imu_path, ref_path, mocap_path):
        need_file(path)
    imu = two_header_table(imu_path, [(f, a) for f in FEET for a in AXES])
    ref = read_reference(ref_path)
    feet, rows, extras, runs, sync = {}, [], [], [], {}
    for foot in FEET:
        heading, pitch = mocap_headings(mocap_path, foot)
        sync[foot] = sync_lag(pitch, imu[(foot, "gyr_y")])
        csv_path = os.path.join(workdir, f"gaitmap_{foot}.csv")
        table = np.column_stack([imu["index"] / GAITMAP_RATE_HZ]
                                + [imu[(foot, a)] for a in AXES])
        np.savetxt(csv_path, table, delimiter=",", fmt="%.17g", comments="",
                   header="time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n"
                          f"# gaitmap imu_sample {foot}: time_s = index / 204.8 Hz; "
                          "gyro deg/s, acc m/s^2")
        strides, early, summary = run_gaitd(
            binary, csv_path, ["--gyro-unit", "deg/s", "--accel-unit", "m/s2",
                               "--rate", str(GAITMAP_RATE_HZ)],
            args.passthrough, os.path.join(workdir, f"gaitmap_{foot}_strides.jsonl"),
            f"{imu_path} ({foot})", os.path.join(workdir, f"gaitmap_{foot}_early.jsonl"))
        early_of = {e["index"]: e for e in early}
        runs.append(summary.replace(workdir + os.sep, ""))
        refs = ref[foot]
        m = match(refs, strides, args.tolerance)

        def mocap_row(sample):
            return int(np.clip(round(sample * MOCAP_RATE_HZ / GAITMAP_RATE_HZ), 0,
                               heading.size - 1))

        # early: the early estimate (EARLY) of each matched stride that has one.
        err = {"all": [], "straight": [], "turning": [], "valid": [], "early": []}
        invalid = []
        for i, r in enumerate(refs):
            dh = wrap_deg(heading[mocap_row(r["end_sample"])]
                          - heading[mocap_row(r["start_sample"])])
            turning = abs(dh) > args.turn_deg
            row = {"foot": FOOT_SHORT[foot], "s_id": r["s_id"], "ref_start_s": r["start_s"],
                   "ref_end_s": r["end_s"], "ref_m": r["length_m"], "ref_heading_deg": dh,
                   "turning": turning}
            if i in m:
                s = strides[m[i]]
                e = s["length_m"] - r["length_m"]
                row.update(est=s["index"], est_m=s["length_m"], error_m=e,
                           est_heading_deg=s.get("heading_change_deg"), valid=s["valid"],
                           reason=s.get("reason", ""))
                err["all"].append(e)
                err["turning" if turning else "straight"].append(e)
                if s["index"] in early_of:
                    early_m = early_of[s["index"]]["length_m"]
                    row.update(early_m=early_m)
                    err["early"].append(early_m - r["length_m"])
                if s["valid"]:
                    err["valid"].append(e)
                else:
                    invalid.append(row)
            rows.append(row)
        span = (refs[0]["start_s"], refs[-1]["end_s"]) if refs else (0.0, 0.0)
        used = set(m.values())
        n_walk = n_out = 0
        for j, s in enumerate(strides):
            if j in used:
                continue
            walking = s["t_heel_off_s"] < span[1] and s["t_end_s"] > span[0]
            n_walk += walking
            n_out += not walking
            extras.append({"foot": FOOT_SHORT[foot], "stride": s, "walking": walking})
        feet[foot] = {"reference": len(refs), "estimated": len(strides), "matched": len(m),
                      "unmatched": len(refs) - len(m), "extra_walking": n_walk,
                      "extra_outside": n_out, "invalid_matched": len(invalid),
                      "turning_reference": sum(1 for r in rows
                                               if r["foot"] == FOOT_SHORT[foot] and r["turning"]),
                      **stats(err["all"]), "straight": stats(err["straight"]),
                      "turning": stats(err["turning"]), "valid_only": stats(err["valid"]),
                      "early": stats(err["early"]), "_err": err, "_invalid": invalid}
    both = {k: sum(feet[f][k] for f in FEET)
            for k in ("reference", "estimated", "matched", "unmatched", "extra_walking",
                      "extra_outside", "invalid_matched", "turning_reference")}
    cat = {g: sum((feet[f]["_err"][g] for f in FEET), []) for g in feet[FEET[0]]["_err"]}
    both.update(stats(cat["all"]), straight=stats(cat["straight"]),
                turning=stats(cat["turning"]), valid_only=stats(cat["valid"]),
                early=stats(cat["early"]))
    invalid = sum((feet[f]["_invalid"] for f in FEET), [])
    for f in FEET:
        del feet[f]["_err"], feet[f]["_invalid"]
    both["left"], both["right"] = feet["left_sensor"], feet["right_sensor"]
    both["sync_lag_ms"] = {FOOT_SHORT[f]: sync[f][0] * 1000 for f in FEET}
    return both, {"rows": rows, "extras": extras, "invalid": invalid, "runs": runs,
                  "sync": sync}


def report_gaitmap(g, det, args):
    out = ["## gaitmap: 2 × 20 m walk with a turn, motion-capture reference", ""]
    out += [f"- `{s}`" for s in det["runs"]]
    lags = ", ".join(f"{FOOT_SHORT[f]} {lag * 1000:+.1f} ms (r = {r:.3f})"
                     for f, (lag, r) in det["sync"].items())
    out += [f"- mocap/IMU synchronisation check (foot pitch rate, markers vs gyro; IMU − mocap "
            f"time, ±0.2 s in 2.5 ms steps): {lags}; assumed 0 (mocap row i at i/100 s, "
            "IMU sample k at k/204.8 s)", ""]
    rows = []
    for r in det["rows"]:
        matched = "est" in r
        rows.append([
            r["foot"], r["s_id"], f"{r['ref_start_s']:.3f}", f"{r['ref_end_s']:.3f}",
            r["est"] if matched else "—", f"{r['ref_m']:.3f}",
            f"{r['est_m']:.3f}" if matched else "—",
            f"{r['error_m'] * 100:+.1f}" if matched else "—",
            f"{r['ref_heading_deg']:+.1f}",
            fmt(r.get("est_heading_deg"), "+.1f"), "turn" if r["turning"] else "",
            ("yes" if r["valid"] else "no " + r["reason"]) if matched else "unmatched"])
    out += ["### Per reference stride", "",
            md_table(["foot", "s_id", "ref start s", "ref end s", "est", "ref m", "est m",
                      "error cm", "mocap Δheading °", "est Δheading °", "turning", "valid"],
                     rows), ""]
    ex = [[e["foot"], e["stride"]["index"], f"{e['stride']['t_start_s']:.3f}",
           f"{e['stride']['t_end_s']:.3f}", f"{e['stride']['length_m']:.3f}",
           fmt(e["stride"].get("heading_change_deg"), "+.1f"),
           "yes" if e["stride"]["valid"] else "no " + e["stride"].get("reason", ""),
           "during walking" if e["walking"] else "outside (standing)"] for e in det["extras"]]
    out += ["### Extra estimated strides (matched to no reference stride)", "",
            md_table(["foot", "est", "start s", "end s", "length m", "Δheading °", "valid",
                      "where"], ex) if ex else "none", ""]
    counts, errs = [], []
    for name, d in (("left", g["left"]), ("right", g["right"]), ("both", g)):
        counts.append([name, d["reference"], d["estimated"], d["matched"], d["unmatched"],
                       d["extra_walking"], d["extra_outside"], d["invalid_matched"],
                       d["turning_reference"]])
        groups = [("all", d)] + [(k, d[k]) for k in ("straight", "turning")]
        if d["valid_only"]["n"] != d["n"]:
            groups.append(("valid only", d["valid_only"]))
        groups.append(("early estimate (EARLY)", d["early"]))
        for grp, s in groups:
            errs.append([name, grp, s["n"], fmt(s["mean_cm"], "+.1f"), fmt(s["sd_cm"]),
                         fmt(s["mae_cm"]), fmt(s["max_abs_cm"])])
    out += ["### Strides", "",
            md_table(["foot", "reference", "estimated", "matched", "unmatched",
                      "extra during walking", "extra outside", "invalid matched",
                      "turning (ref)"], counts), "",
            f"### Stride length error (estimated − reference), cm; turning = |Δheading| > "
            f"{args.turn_deg:g}°", "",
            md_table(["foot", "strides", "n", "mean", "SD", "MAE", "max \\|error\\|"], errs), ""]
    inv = [f"- {r['foot']} s_id {r['s_id']} (est {r['est']}): {r['reason'] or '?'}"
           for r in det["invalid"]]
    out += ["Invalid matched strides:", ""] + (inv or ["- none"]) + [""]
    return "\n".join(out)


# ----------------------------------------------------------------------------- x-io

def convert_xio(src, dst):
    """Write the offline CSV (original number text kept); returns the time column, s."""
    with open(need_file(src)) as f:
        header = [h.strip().strip('"') for h in f.readline().strip().split(",")]
        lower = [h.lower() for h in header]
        missing = [c for c in XIO_COLUMNS if c.lower() not in lower]
        if missing:
            raise Failure(f"{src}: missing columns: {', '.join(missing)}")
        idx = [lower.index(c.lower()) for c in XIO_COLUMNS]
        times = []
        with open(dst, "w") as o:
            o.write("time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n"
                    f"# {os.path.basename(src)}: time s, gyro deg/s, acc g\n")
            for n, line in enumerate(f, 2):
                if not line.strip():
                    continue
                fields = line.strip().split(",")
                try:
                    times.append(float(fields[idx[0]]))
                    o.write(",".join(fields[i] for i in idx) + "\n")
                except (ValueError, IndexError):
                    raise Failure(f"{src}:{n}: bad row")
    if not times:
        raise Failure(f"{src}: no data rows")
    return np.asarray(times)


def evaluate_xio(args, binary, workdir, key, name):
    src = os.path.join(args.xio_dir, name)
    csv_path = os.path.join(workdir, f"{key}.csv")
    traj_path = os.path.join(workdir, f"{key}_trajectory.csv")
    t = convert_xio(src, csv_path)
    dt = np.diff(t)
    strides, _, summary = run_gaitd(
        binary, csv_path, ["--gyro-unit", "deg/s", "--accel-unit", "g",
                           "--trajectory", traj_path],
        args.passthrough, os.path.join(workdir, f"{key}_strides.jsonl"), src)
    # No rows when no foot-flat was found (no origin): the loop figures are then n/a.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        traj = load_numbers(need_file(traj_path), 1, allow_empty=True)
    if traj.size and traj.shape[1] < 8:
        raise Failure(f"{traj_path}: expected 8 columns time_s,qw,qx,qy,qz,px,py,pz")
    traj = traj.reshape(-1, 8) if traj.size else np.zeros((0, 8))
    p = traj[:, 5:7]
    err_mm = float(np.hypot(*(p[-1] - p[0]))) * 1000.0 if len(p) else None
    dist = float(sum(s["length_m"] for s in strides))
    drift_deg, drift_err_mm = best_heading_drift(p)
    rate_used = re.search(r"at ([0-9.]+) Hz", summary)
    res = {
        "samples": int(t.size), "duration_s": float(t[-1] - t[0]),
        "repeated_timestamps": int(np.count_nonzero(dt == 0)),
        "median_rate_hz": float(1.0 / np.median(dt)) if dt.size else None,
        "rate_used_hz": float(rate_used.group(1)) if rate_used else None,
        "strides": len(strides), "valid": sum(1 for s in strides if s["valid"]),
        "invalid": sum(1 for s in strides if not s["valid"]),
        "distance_strides_m": dist,
        "path_length_m": float(np.hypot(*np.diff(p, axis=0).T).sum()) if len(p) else None,
        "final_error_mm": err_mm,
        "error_percent": err_mm / 10.0 / dist if dist > 0 and err_mm is not None else None,
        "heading_change_deg": float(sum(s.get("heading_change_deg", 0.0) for s in strides)),
        "closing_drift_deg": drift_deg,
        "closing_drift_error_mm": drift_err_mm,
        "trajectory_rows": int(traj.shape[0]),
        "trajectory_time_steps_back": int(np.count_nonzero(np.diff(traj[:, 0]) < 0)),
    }
    return res, {"summary": summary.replace(workdir + os.sep, ""), "strides": strides,
                 "traj": traj, "source": src}


def best_heading_drift(p):
    """A diagnostic, not a correction: the heading drift, growing linearly with the distance
    along the path, whose removal closes the loop best, and the end error left after it.
    Heading drift moves the end point; a scale error in stride length does not (a scaled
    closed loop is closed), so what this cannot remove is the part of the error that no
    heading drift of this shape explains (within-stride errors, uneven length errors)."""
    if len(p) < 2:
        return None, None
    step = np.diff(p, axis=0)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*step.T))])[:-1] + np.hypot(*step.T) / 2
    total = s[-1] + np.hypot(*step[-1]) / 2
    best = (None, None)
    for deg in np.arange(-10.0, 10.0001, 0.05):
        a = -np.deg2rad(deg) * s / total
        c, sn = np.cos(a), np.sin(a)
        end = np.array([(c * step[:, 0] - sn * step[:, 1]).sum(),
                        (sn * step[:, 0] + c * step[:, 1]).sum()])
        err = float(np.hypot(*end)) * 1000.0
        if best[1] is None or err < best[1]:
            best = (float(deg), err)
    return best


def report_xio(key, r, det):
    title = {"xio_short": "short loop (~25 m)", "xio_long": "long loop (~60 m)"}[key]
    reasons = sorted({s.get("reason", "") for s in det["strides"] if not s["valid"]})
    rows = [
        ["samples (time from `Time (s)`)", f"{r['samples']} over {r['duration_s']:.2f} s"],
        ["repeated time stamps (zero steps)", r["repeated_timestamps"]],
        ["median rate / rate gaitd used", f"{fmt(r['median_rate_hz'], '.3f')} / "
                                          f"{fmt(r['rate_used_hz'], '.3f')} Hz"],
        ["strides (valid / invalid)", f"{r['strides']} ({r['valid']} / {r['invalid']})"
         + (f" — {', '.join(reasons)}" if reasons else "")],
        ["distance walked: sum of stride lengths", f"{r['distance_strides_m']:.2f} m"],
        ["horizontal path length of the trajectory", f"{fmt(r['path_length_m'], '.2f')} m"],
        ["final horizontal position error", f"{fmt(r['final_error_mm'], '.0f')} mm"],
        ["error / distance walked", f"{fmt(r['error_percent'], '.2f')} %"],
        ["total heading change (sum over strides)", f"{r['heading_change_deg']:+.1f}°"],
        ["diagnostic: heading drift (linear in distance) that closes the loop best",
         f"{fmt(r['closing_drift_deg'], '+.2f')}° over the walk"],
        ["diagnostic: final error left after removing that drift",
         f"{fmt(r['closing_drift_error_mm'], '.0f')} mm"],
    ]
    out = [f"## x-io {title}: {os.path.basename(det['source'])}", "",
           f"- `{det['summary']}`", "", md_table(["figure", "value"], rows), ""]
    if r["trajectory_rows"] != r["samples"] or r["trajectory_time_steps_back"]:
        out += [f"Note: the trajectory has {r['trajectory_rows']} rows for {r['samples']} "
                f"samples; its time steps back {r['trajectory_time_steps_back']} time(s).", ""]
    return "\n".join(out)


# ----------------------------------------------------------------------------- summary

def report_summary(s):
    g, xs, xl = s["gaitmap"], s["xio_short"], s["xio_long"]
    na = "—"
    loop = lambda x, k, spec: fmt(x[k], spec)  # noqa: E731
    rows = [
        ["strides (gaitmap: matched / reference)", f"{g['matched']} / {g['reference']}",
         f"{xs['strides']} ({xs['invalid']} invalid)",
         f"{xl['strides']} ({xl['invalid']} invalid)", ""],
        ["extra strides during walking / outside", f"{g['extra_walking']} / {g['extra_outside']}",
         na, na, ""],
        ["stride length bias (mean error), cm", fmt(g["mean_cm"], "+.1f"), na, na,
         "gaitmap's pipeline on this recording ≈ −3"],
        ["stride length SD, cm", fmt(g["sd_cm"]), na, na, "gaitmap's pipeline ≈ 4"],
        ["stride length MAE, cm (straight / turning)",
         f"{fmt(g['mae_cm'])} ({fmt(g['straight']['mae_cm'])} / {fmt(g['turning']['mae_cm'])})",
         na, na, "gaitmap benchmark 4.0–6.1; Rampp et al. 2015: 6.26"],
        ["max \\|stride error\\|, cm", fmt(g["max_abs_cm"]), na, na, ""],
        ["early estimate (EARLY): MAE, cm (bias / SD)",
         f"{fmt(g['early']['mae_cm'])} ({fmt(g['early']['mean_cm'], '+.1f')} / "
         f"{fmt(g['early']['sd_cm'])})", na, na, "made 90 ms after the foot-flat's onset"],
        ["distance walked (stride sum), m", na, loop(xs, "distance_strides_m", ".2f"),
         loop(xl, "distance_strides_m", ".2f"), "~25 / ~60"],
        ["final position error, mm", na, loop(xs, "final_error_mm", ".0f"),
         loop(xl, "final_error_mm", ".0f"), "x-io's own: 82 short / 421 long"],
        ["final error / distance, %", na, loop(xs, "error_percent", ".2f"),
         loop(xl, "error_percent", ".2f"), "x-io's own ≈ 0.3 / 0.7 (of ~25 / ~60 m)"],
        ["total heading change, °", na, loop(xs, "heading_change_deg", "+.1f"),
         loop(xl, "heading_change_deg", "+.1f"), "±360 for one loop"],
        ["heading drift that best closes the loop, ° (diagnostic)", na,
         loop(xs, "closing_drift_deg", "+.2f"), loop(xl, "closing_drift_deg", "+.2f"), ""],
        ["final error after removing it, mm (diagnostic)", na,
         loop(xs, "closing_drift_error_mm", ".0f"), loop(xl, "closing_drift_error_mm", ".0f"),
         "what no heading drift explains"],
    ]
    return "\n".join(["## Summary", "",
                      md_table(["figure", "gaitmap (both feet)", "x-io short", "x-io long",
                                "anchor"], rows), ""])


# ----------------------------------------------------------------------------- plots

def write_plots(d, gdet, xdets, summary):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    os.makedirs(d, exist_ok=True)
    rows = [r for r in gdet["rows"] if "est" in r]
    colour = {"left": "tab:blue", "right": "tab:orange"}

    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    for foot in ("left", "right"):
        rr = [r for r in rows if r["foot"] == foot]
        ax.scatter([r["ref_m"] for r in rr], [r["est_m"] for r in rr], s=22,
                   c=colour[foot], label=f"{foot} foot")
    turn = [r for r in rows if r["turning"]]
    if turn:
        ax.scatter([r["ref_m"] for r in turn], [r["est_m"] for r in turn], s=110,
                   facecolors="none", edgecolors="k", label="turning stride")
    lim = [0.0, max([r["ref_m"] for r in rows] + [r["est_m"] for r in rows] + [1.0]) * 1.05]
    ax.plot(lim, lim, "k--", lw=0.8, label="identity")
    ax.set(xlim=lim, ylim=lim, xlabel="reference stride length (m)",
           ylabel="gaitd stride length (m)", title="gaitmap: estimated vs motion capture")
    ax.set_aspect("equal")
    ax.legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(os.path.join(d, "gaitmap_scatter.png"), dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for foot in ("left", "right"):
        rr = [r for r in rows if r["foot"] == foot]
        ax.scatter([(r["ref_m"] + r["est_m"]) / 2 for r in rr],
                   [r["error_m"] * 100 for r in rr], s=22, c=colour[foot], label=f"{foot} foot")
    if turn:
        ax.scatter([(r["ref_m"] + r["est_m"]) / 2 for r in turn],
                   [r["error_m"] * 100 for r in turn], s=110, facecolors="none",
                   edgecolors="k", label="turning stride")
    g = summary["gaitmap"]
    if g["mean_cm"] is not None:
        ax.axhline(g["mean_cm"], color="k", lw=1, label=f"mean {g['mean_cm']:+.1f} cm")
        for sgn in (-1, 1):
            ax.axhline(g["mean_cm"] + sgn * 1.96 * g["sd_cm"], color="k", ls="--", lw=0.8,
                       label="±1.96 SD" if sgn > 0 else None)
    ax.set(xlabel="mean of gaitd and reference (m)", ylabel="gaitd − reference (cm)",
           title="gaitmap: Bland–Altman")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(d, "gaitmap_bland_altman.png"), dpi=120)
    plt.close(fig)

    for key, det in xdets.items():
        t = det["traj"]
        fig, ax = plt.subplots(figsize=(6, 6))
        ax.plot(t[:, 5], t[:, 6], lw=0.8, color="tab:blue", label="trajectory")
        ends = np.array([s["position_end_m"][:2] for s in det["strides"]
                         if "position_end_m" in s]).reshape(-1, 2)
        ax.plot(ends[:, 0], ends[:, 1], ".", color="tab:orange", ms=6, label="stride ends")
        if len(t):
            ax.plot(t[0, 5], t[0, 6], "go", ms=9, label="start")
            ax.plot(t[-1, 5], t[-1, 6], "rs", ms=9, label="end")
        ax.set_aspect("equal", adjustable="datalim")
        x = summary[key]
        ax.set(xlabel="x (m)", ylabel="y (m)",
               title=f"x-io {key.split('_')[1]} walk: end error "
                     f"{fmt(x['final_error_mm'], '.0f')} mm ({fmt(x['error_percent'], '.2f')} %)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(d, f"{key}_path.png"), dpi=120)
        plt.close(fig)


# ----------------------------------------------------------------------------- limits

def check_limits(path, summary):
    """Violations as messages; raises Failure for an unreadable file or unknown keys."""
    try:
        with open(path) as f:
            limits = json.load(f)
    except OSError as e:
        raise Failure(f"{path}: {e.strerror}")
    except json.JSONDecodeError as e:
        raise Failure(f"{path}:{e.lineno}: not JSON: {e.msg}")
    unknown, violations = [], []

    def walk(lim, fig, prefix):
        if not isinstance(lim, dict):
            unknown.append(prefix.rstrip(".") + " (not an object)")
            return
        for k, v in lim.items():
            name = prefix + k
            if isinstance(v, dict):
                if isinstance(fig.get(k), dict):
                    walk(v, fig[k], name + ".")
                else:
                    unknown.append(name)
                continue
            m = re.fullmatch(r"(abs_)?(.+)_(min|max)", k)
            if (not m or m.group(2) not in fig or isinstance(v, bool)
                    or not isinstance(v, (int, float))
                    or not isinstance(fig[m.group(2)], (int, float, type(None)))):
                unknown.append(name)
                continue
            key = prefix + m.group(2)
            value = fig[m.group(2)]
            if value is None:
                violations.append(f"{key} = n/a, limit {m.group(3)} {v}")
                continue
            shown = abs(value) if m.group(1) else value
            label = f"|{key}|" if m.group(1) else key
            if (m.group(3) == "min" and shown < v) or (m.group(3) == "max" and shown > v):
                rel = "<" if m.group(3) == "min" else ">"
                violations.append(f"{label} = {shown:.4g} {rel} {m.group(3)} {v:g}")
    walk(limits, summary, "")
    if unknown:
        raise Failure(f"{path}: unknown limit keys: {', '.join(unknown)}")
    return violations


# ----------------------------------------------------------------------------- main

def main(argv):
    args = parse_args(argv)
    if args.skip_missing:
        missing = [d for d in (args.gaitmap_dir, args.xio_dir) if not os.path.isdir(d)]
        if missing:
            print(f"{PROG}: skipped: no data folder {', '.join(missing)}", file=sys.stderr)
            return 77
    if args.keep:
        os.makedirs(args.keep, exist_ok=True)
    workdir = args.keep or tempfile.mkdtemp(prefix="gaitd_accuracy_")
    try:
        src, binary = snapshot_binary(args.binary, workdir, args.wait)
        gaitmap, gdet = evaluate_gaitmap(args, binary, workdir)
        summary = {"gaitmap": gaitmap}
        xdets = {}
        for key, name in XIO_WALKS:
            summary[key], xdets[key] = evaluate_xio(args, binary, workdir, key, name)
        built = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(os.path.getmtime(binary)))
        print(f"# gaitd accuracy on recorded walks\n\n- gaitd-offline: `{src}` (built {built})\n"
              f"- estimator arguments for every run: `{' '.join(args.passthrough) or '(none)'}`\n")
        print(report_gaitmap(gaitmap, gdet, args))
        for key, _ in XIO_WALKS:
            print(report_xio(key, summary[key], xdets[key]))
        print(report_summary(summary))
        summary["gaitd_offline"] = src
        summary["passthrough"] = args.passthrough
        summary["anchors"] = ANCHORS
        if args.json:
            with open(args.json, "w") as f:
                json.dump(summary, f, indent=2)
                f.write("\n")
        if args.plots:
            write_plots(args.plots, gdet, xdets, summary)
        if args.check:
            violations = check_limits(args.check, summary)
            if violations:
                print(f"{PROG}: {len(violations)} limit(s) of {args.check} violated:",
                      file=sys.stderr)
                for v in violations:
                    print(f"  {v}", file=sys.stderr)
                return 1
            print(f"{PROG}: all limits of {args.check} met", file=sys.stderr)
        return 0
    except Failure as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # e.g. --json / --plots not writable
        print(f"{PROG}: error: {e.filename or ''}: {e.strerror}", file=sys.stderr)
        return 2
    finally:
        if not args.keep:
            shutil.rmtree(workdir, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
