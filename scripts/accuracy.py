#!/usr/bin/python3
"""Accuracy of gaitd-offline on the real recordings of ../shared/data (its README.md).

Usage:
    /usr/bin/python3 scripts/accuracy.py [--only gaitmap,xio,ipol] [--gaitd-offline PATH]
                                         [--json FILE] [--plots DIR] [--check LIMITS.json]
                                         [--write-limits FILE] [--keep DIR] [-- GAITD ARGS...]
    /usr/bin/python3 scripts/accuracy.py --gaps [--gap-rates 1,3,8] [--gap-seeds 3]
    e.g. /usr/bin/python3 scripts/accuracy.py --check tests/accuracy/limits.json -- --cycles 2

Every recording is run with only the unit / rate flags it needs; arguments after "--" (the
estimator settings) are passed to every run alike. The binary is copied into the work folder
once, so all runs use the same build even while it is being rebuilt. The runs go in parallel
(os.cpu_count() workers, --jobs). Markdown on stdout; it starts with one summary table of
every corpus against the goals of issue 26.

Input. Every recording is passed to gaitd-offline as it is (`--input ORIGINAL --format auto`,
and for gaitmap `--sensor FOOT`, the sensor of the two in the file): its reader takes Xsens MT
Manager text, x-io CSV and gaitmap CSV (docs/offline-csv.md). `gaitd-offline --help` is read
once at the start; a binary whose help lists no `--format` is refused (exit status 2, one
line naming it).

1. gaitmap (gaitmap/, 2 x 20 m walk with a turn, both feet, motion capture). Per foot:
   gaitd-offline --input imu_sample.csv --format auto --sensor FOOT --gyro-unit deg/s
                 --accel-unit m/s2 --rate 204.8 --strides S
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

3. ipol-gait (ipol-gait/, 13 subjects, 76 trials, both feet, Xsens MTw at 100 Hz; each trial:
   stand, walk 10 m, U-turn, walk 10 m back, stop). Per foot recording S-T_lf.txt / _rf.txt:
   gaitd-offline --input F --gyro-unit rad/s --accel-unit m/s2 --strides S
   time = PacketCounter / 100 s (packets are lost; the row number is not time). Events of
   S-T.json in PacketCounter units, / 100 to seconds. A gaitd stride's motion midpoint is
   (t_heel_off_s + t_end_s) / 2.
   - Matching: each annotated step [foot_off, foot_strike] of that foot is a candidate for
     every stride whose motion midpoint lies in [foot_off - 0.15 s, foot_strike + 0.15 s]
     (--ipol-tolerance); pairs are taken one-to-one, the smallest |stride midpoint - step
     midpoint| first. Steps found = matched steps / annotated steps, split into straight
     (step midpoint outside [UTurnBoundaries]) and U-turn (inside).
   - Strides in the trial: matched, or motion midpoint in [TrialBoundaries[0] - 0.15 s,
     TrialBoundaries[1] + 0.15 s]; the others are "outside the trial" (standing; not errors,
     reported apart). Precision = matched strides / strides in the trial. Strides are counted
     valid and invalid apart; a matched invalid stride counts as found, and the matched
     invalid strides are counted with their reasons.
   - Recordings with no stride at all, and with no valid stride.
   - Stride time: for consecutive annotated steps n, n+1 of one foot that are both matched,
     annotated = foot_strike(n+1) - foot_strike(n); gaitd's = t_ic_s(n+1) - t_ic_s(n) of the
     matched strides when both have a finite t_ic_s, else t_end_s(n+1) - t_end_s(n) (the
     foot-flat onsets that follow the two foot strikes; t_start_s would be the onsets before
     the two foot-offs, a step early, and for a walk's first step the start of standing);
     the report says how many pairs used which. Error: MAE (and mean), ms.
   - IC and FC timing: matched strides with a finite t_ic_s (t_fc_s): t_ic_s - foot_strike
     (t_fc_s - foot_off) of the step; mean (bias), SD, MAE in ms; "—" when no stride has it.
   - Walked distance per 10 m leg: leg 1 = the valid strides whose motion midpoint lies in
     [TrialBoundaries[0], UTurnBoundaries[0]], leg 2 = in [UTurnBoundaries[1],
     TrialBoundaries[1]]; per foot and leg the sum of length_m (0 m when there is none).
     Over all legs: median, 5th percentile, min, the number below 8 m. Left against right
     over the trial (the goal's figure; both feet stand side by side before and after it):
     |L - R| / mean(L, R) of each foot's sum of valid length_m over the recording, median and
     95th percentile over the trials, %; also per trial and leg (legs where both are 0 left
     out), without a goal (a leg's end is no common moment of both feet).
   - U-turn heading: per foot, the sum of heading_change_deg of every stride (valid or not)
     whose motion midpoint lies in [UTurnBoundaries[0] - 1 s, UTurnBoundaries[1] + 1 s];
     error = | |sum| - 180 deg |; median and 95th percentile.
   Percentiles are numpy's (linear interpolation). Per subject: steps found, precision,
   stride-time MAE, the median leg, the median L/R difference.

Every corpus also gets the counts of the stride JSON (valid, invalid, each reason word, the
notes) and the sum of the counters of gaitd-offline's summary line (stderr).

--gaps (a separate mode): the gap experiment. write_gap_recording() writes each of gaitmap's
feet as test data in gaitd's own CSV (time_s,gyro_x,...,acc_z, deg/s and m/s2; time_s =
sample index / 204.8 s, so a dropped sample leaves a gap in time); 1 %, 3 % and 8 % (--gap-rates) of the samples are dropped in bursts of 1-10
consecutive samples (length uniform in 1..10, start uniform at random over the recording
without its first and last second; bursts are drawn until the loss is reached, so they may
touch or overlap), seeds 1..--gap-seeds, independent for each foot. gaitd-offline runs with
the defaults (time from the column; no --rate) on each, and every run is scored against
motion capture exactly as gaitmap above; 0 % is the same file without drops. Table: loss,
seed, samples dropped, longest gap, matched strides, MAE and bias (all matched strides and
valid only), the change in MAE against 0 %, invalid matched strides with their reasons,
strides with the "gap" note (JSON field notes) and the total of samples_lost, where present.
--gap-fill measures what the lost signal costs, apart from how gaitd bridges it: the dropped
samples are written back, reconstructed, so gaitd sees no gap. linear: the straight line
between the two samples around the gap (what gaitd's bridge integrates). cubic: a cubic
Hermite with central-difference slopes at the two samples around the gap (the samples next
to them, across the gap). true-rate / true-force: linear, but the true rate (or specific
force) kept, so the other one alone is lost. previous-cycle: the same foot's signal one
stride earlier (period = the last stride before the gap in the lossless run, end to end;
shift within +-15 % of it by the least squares fit of the 10 samples before the gap and the
one after, gyro in units of 100 deg/s, acc of 10 m/s2), plus the straight line that makes
it meet the two samples around the gap; where no period is known, linear.

Options: --json FILE writes the summary figures; --plots DIR writes gaitmap_scatter.png,
gaitmap_bland_altman.png, xio_short_path.png, xio_long_path.png, ipol_legs.png;
--check LIMITS.json compares the summary with limits {"SECTION": {"KEY_min" | "KEY_max" |
"abs_KEY_max": number, nested dicts for nested sections}} and exits 1 listing every
violation (sections of corpora left out by --only are not checked); --write-limits FILE
writes the measured figures as such a file with the slack of LIMIT_SPEC applied (below; the
sections of corpora not run are kept from FILE if it exists). Exit status: 0 success,
1 limits violated, 2 bad input, limits file or gaitd-offline failure (one line on stderr),
77 data missing with --skip-missing.
Needs numpy; matplotlib for --plots (Debian python3-numpy, python3-matplotlib).
"""

import argparse
import collections
import concurrent.futures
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
CORPORA = ("gaitmap", "xio", "ipol")
SECTION_CORPUS = {"gaitmap": "gaitmap", "xio_short": "xio", "xio_long": "xio", "ipol": "ipol"}
GAITMAP_RATE_HZ = 204.8
MOCAP_RATE_HZ = 100.0
FEET = ("left_sensor", "right_sensor")
FOOT_SHORT = {"left_sensor": "left", "right_sensor": "right"}
MARKER = {"left_sensor": "L", "right_sensor": "R"}
AXES = ("gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z")
GAP_CSV_HEADER = "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z"
GAP_FILLS = ("none", "linear", "cubic", "true-rate", "true-force", "previous-cycle")
XIO_TIME_COLUMN = "Time (s)"
XIO_WALKS = (("xio_short", "short_walk.csv"), ("xio_long", "long_walk.csv"))
IPOL_SIDES = (("lf", "Left"), ("rf", "Right"))
IPOL_UTURN_MARGIN_S = 1.0
IPOL_SHORT_LEG_M = 8.0
UNIT_ARGS = {
    "gaitmap": ["--gyro-unit", "deg/s", "--accel-unit", "m/s2", "--rate", str(GAITMAP_RATE_HZ)],
    "xio": ["--gyro-unit", "deg/s", "--accel-unit", "g"],
    "ipol": ["--gyro-unit", "rad/s", "--accel-unit", "m/s2"],
}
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
    p.add_argument("--only", default=",".join(CORPORA),
                   help="the corpora to evaluate, comma-separated, of "
                        + ", ".join(CORPORA) + " (default: all)")
    p.add_argument("--gaitmap-dir", default=os.path.join(DATA, "gaitmap"),
                   help="gaitmap files (default: %(default)s)")
    p.add_argument("--xio-dir", default=os.path.join(DATA, "xio"),
                   help="x-io files (default: %(default)s)")
    p.add_argument("--ipol-dir", default=os.path.join(DATA, "ipol-gait"),
                   help="ipol-gait files (default: %(default)s)")
    p.add_argument("--skip-missing", action="store_true",
                   help="exit with status 77 (a skipped test for ctest) when a data folder "
                        "is missing, instead of failing")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                   help="gaitd-offline runs at once (default: %(default)s)")
    p.add_argument("--tolerance", type=float, default=0.25,
                   help="gaitmap: largest border distance for a match, s (default: %(default)s)")
    p.add_argument("--turn-deg", type=float, default=20.0,
                   help="gaitmap: turning stride: |heading change| above this, deg "
                        "(default: %(default)s)")
    p.add_argument("--ipol-tolerance", type=float, default=0.15,
                   help="ipol-gait: a step's window reaches this far beyond its foot-off and "
                        "foot-strike, s (default: %(default)s)")
    p.add_argument("--gaps", action="store_true",
                   help="run the gap experiment on gaitmap instead of the evaluation")
    p.add_argument("--gap-rates", default="1,3,8",
                   help="--gaps: sample loss, %% (default: %(default)s)")
    p.add_argument("--gap-seeds", type=int, default=3,
                   help="--gaps: seeds per loss rate, 1..N (default: %(default)s)")
    p.add_argument("--gap-fill", choices=GAP_FILLS, default="none",
                   help="--gaps: what stands in for the dropped samples: none (left out: "
                        "gaitd bridges the gap), or a reconstruction written in their place "
                        "(see the module's help; default: %(default)s)")
    p.add_argument("--json", metavar="FILE", help="write the summary figures as JSON")
    p.add_argument("--plots", metavar="DIR", help="write the PNG figures into DIR")
    p.add_argument("--check", metavar="LIMITS", help="compare the summary with a limits file")
    p.add_argument("--write-limits", metavar="FILE",
                   help="write the measured figures with their slack as a limits file")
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
    args.only = [c.strip() for c in args.only.split(",") if c.strip()]
    bad = [c for c in args.only if c not in CORPORA]
    if bad or not args.only:
        p.error(f"--only: unknown corpus {', '.join(bad) or '(none given)'}; "
                f"choose from {', '.join(CORPORA)}")
    try:
        args.gap_rates = [float(x) for x in args.gap_rates.split(",") if x.strip()]
    except ValueError:
        p.error(f"--gap-rates: not a list of numbers: {args.gap_rates}")
    if any(not 0 < r < 50 for r in args.gap_rates) or args.gap_seeds < 1:
        p.error("--gap-rates must be in (0, 50) %, --gap-seeds >= 1")
    if args.jobs < 1:
        p.error("--jobs must be >= 1")
    return args


def locate_binary(path):
    if path:
        return path if os.path.exists(path) else None
    return next((b for b in DEFAULT_BINARIES if os.path.exists(b)), None)


def snapshot_binary(path, workdir, wait_s):
    """Copy gaitd-offline into workdir (retrying while it is missing or being relinked);
    returns the source, the copy and its --help text."""
    deadline = time.monotonic() + wait_s
    while True:
        src = locate_binary(path)
        why = f"{path or 'build/{release,dev,ci}/daemon/gaitd-offline'}: not found"
        if src:
            dst = os.path.join(workdir, "gaitd-offline")
            try:
                shutil.copy2(src, dst)
                r = subprocess.run([dst, "--help"], capture_output=True, text=True, timeout=10)
                if r.returncode == 0:
                    return src, dst, r.stdout
                why = f"{src}: --help exits {r.returncode}"
            except (OSError, subprocess.SubprocessError) as e:
                why = f"{src}: {e}"
        if time.monotonic() > deadline:
            raise Failure(f"{why} (build it, or give --gaitd-offline)")
        time.sleep(1.0)


def require_reader(src, help_text):
    """The binary must read the originals itself: its --help lists --format (and --sensor)."""
    for opt in ("--format", "--sensor"):
        if not re.search(r"^\s*(?:-\w,)?" + opt + r"\b", help_text, re.M):
            raise Failure(f"{src}: its --help lists no {opt}; this script needs a gaitd-offline "
                          "that reads the original recordings (docs/offline-csv.md)")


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


def run_gaitd(binary, input_args, passthrough, strides_path, source, early_path=None,
              extra=()):
    """The strides, the early estimates (with early_path; else none) and the summary line."""
    cmd = [binary] + input_args + list(extra) + ["--strides", strides_path]
    if early_path:
        cmd += ["--early", early_path]
    cmd += passthrough
    r = subprocess.run(cmd, capture_output=True, text=True)
    err = r.stderr.strip()
    if r.returncode != 0:
        raise Failure(f"gaitd-offline failed on {source} ({' '.join(input_args)}; "
                  f"exit {r.returncode}): " + (" | ".join(err.splitlines()) or "no message"))
    summary = [ln for ln in err.splitlines() if ln.strip()]
    return (read_jsonl(strides_path), read_jsonl(early_path) if early_path else [],
            summary[-1] if summary else "")


def run_recording(ctx, kind, src, tag, foot=None, early=False, extra=(), unit_args=None):
    """Run gaitd-offline on one original recording (in a worker thread)."""
    input_args = ["--input", src, "--format", "auto"] + (["--sensor", foot] if foot else [])
    strides_path = os.path.join(ctx["workdir"], tag + "_strides.jsonl")
    early_path = os.path.join(ctx["workdir"], tag + "_early.jsonl") if early else None
    units = UNIT_ARGS[kind] if unit_args is None else unit_args
    source = f"{src}" + (f" ({foot})" if foot else "")
    strides, early_list, summary = run_gaitd(ctx["binary"], input_args + units,
                                             ctx["passthrough"], strides_path, source,
                                             early_path, extra)
    return {"strides": strides, "early": early_list,
            "summary": summary.replace(ctx["workdir"] + os.sep, "")}


def run_all(ctx, jobs):
    """Run {key: (function, args...)} in parallel; {key: result}. The first failure stops."""
    out = {}
    with concurrent.futures.ThreadPoolExecutor(max_workers=ctx["jobs"]) as pool:
        futures = {pool.submit(fn, *a): key for key, (fn, *a) in jobs.items()}
        try:
            for fut in concurrent.futures.as_completed(futures):
                out[futures[fut]] = fut.result()
        except BaseException:
            for f in futures:
                f.cancel()
            raise
    return out


def finite(s, key):
    """s[key] as a float when it is a finite number (absent, null or NaN: None)."""
    v = s.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        return None
    return float(v)


def words(value):
    """A comma-separated word list (or a JSON list of words) as a list."""
    if isinstance(value, list):
        return [str(w) for w in value if str(w)]
    return [w.strip() for w in str(value or "").split(",") if w.strip()]


def summary_counters(line):
    """{counter: n} from the key=value words of gaitd-offline's summary line."""
    tail = line.split(";", 1)[1] if ";" in line else ""
    return {k: int(v) for k, v in re.findall(r"([A-Za-z_]+)=(\d+)", tail)}


def stride_counts(strides_lists, summaries):
    """The stride JSON's counts over a corpus: valid, invalid, reason words, notes, samples
    lost; and the summary lines' counters, summed."""
    reasons, notes, counters = collections.Counter(), collections.Counter(), collections.Counter()
    n = valid = lost = 0
    has_lost = False
    for strides in strides_lists:
        for s in strides:
            n += 1
            valid += bool(s.get("valid"))
            if not s.get("valid"):
                reasons.update(words(s.get("reason")) or ["?"])
            notes.update(words(s.get("notes")))
            if finite(s, "samples_lost") is not None:
                has_lost = True
                lost += int(s["samples_lost"])
    for line in summaries:
        counters.update(summary_counters(line))
    return {"strides": n, "valid": valid, "invalid": n - valid,
            "reasons": dict(sorted(reasons.items())), "notes": dict(sorted(notes.items())),
            "samples_lost": lost if has_lost else None,
            "counters": dict(sorted(counters.items()))}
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


def gaitmap_reference(args):
    """The gaitmap files, the IMU table, the reference strides, the mocap headings and the
    synchronisation check."""
    d = args.gaitmap_dir
    paths = {"imu": os.path.join(d, "imu_sample.csv"),
             "ref": os.path.join(d, "derived_mocap_stride_length_per_stride.csv"),
             "mocap": os.path.join(d, "mocap_sample.csv")}
    for path in paths.values():
        need_file(path)
    imu = two_header_table(paths["imu"], [(f, a) for f in FEET for a in AXES])
    ref = read_reference(paths["ref"])
    headings, sync = {}, {}
    for foot in FEET:
        headings[foot] = mocap_headings(paths["mocap"], foot)
        sync[foot] = sync_lag(headings[foot][1], imu[(foot, "gyr_y")])
    return {"paths": paths, "imu": imu, "ref": ref, "headings": headings, "sync": sync}


def score_gaitmap(args, gref, runs):
    """Score the strides of both feet (runs[foot]: strides, early) against motion capture."""
    feet, rows, extras = {}, [], []
    all_strides = []
    for foot in FEET:
        heading = gref["headings"][foot][0]
        strides = runs[foot]["strides"]
        all_strides.append(strides)
        early_of = {e["index"]: e for e in runs[foot].get("early", [])}
        refs = gref["ref"][foot]
        m = match(refs, strides, args.tolerance)

        def mocap_row(sample):
            return int(np.clip(round(sample * MOCAP_RATE_HZ / GAITMAP_RATE_HZ), 0,
                               heading.size - 1))

        # early: the early estimate (EARLY) of each matched stride that has one.
        err = {"all": [], "straight": [], "turning": [], "valid": [], "early": []}
        invalid, gap_noted, lost = [], 0, 0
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
                gap_noted += "gap" in words(s.get("notes"))
                lost += int(finite(s, "samples_lost") or 0)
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
                      "gap_noted_matched": gap_noted, "samples_lost_matched": lost,
                      "turning_reference": sum(1 for r in rows
                                               if r["foot"] == FOOT_SHORT[foot] and r["turning"]),
                      **stats(err["all"]), "straight": stats(err["straight"]),
                      "turning": stats(err["turning"]), "valid_only": stats(err["valid"]),
                      "early": stats(err["early"]), "_err": err, "_invalid": invalid}
    both = {k: sum(feet[f][k] for f in FEET)
            for k in ("reference", "estimated", "matched", "unmatched", "extra_walking",
                      "extra_outside", "invalid_matched", "gap_noted_matched",
                      "samples_lost_matched", "turning_reference")}
    cat = {g: sum((feet[f]["_err"][g] for f in FEET), []) for g in feet[FEET[0]]["_err"]}
    both.update(stats(cat["all"]), straight=stats(cat["straight"]),
                turning=stats(cat["turning"]), valid_only=stats(cat["valid"]),
                early=stats(cat["early"]))
    invalid = sum((feet[f]["_invalid"] for f in FEET), [])
    for f in FEET:
        del feet[f]["_err"], feet[f]["_invalid"]
    both["left"], both["right"] = feet["left_sensor"], feet["right_sensor"]
    both["sync_lag_ms"] = {FOOT_SHORT[f]: gref["sync"][f][0] * 1000 for f in FEET}
    both["counts"] = stride_counts(all_strides, [runs[f]["summary"] for f in FEET])
    return both, {"rows": rows, "extras": extras, "invalid": invalid,
                  "runs": [runs[f]["summary"] for f in FEET], "sync": gref["sync"]}


def gaitmap_jobs(ctx, gref):
    src = gref["paths"]["imu"]
    return {("gaitmap", foot): (run_recording, ctx, "gaitmap", src, f"gaitmap_{foot}", foot,
                                True) for foot in FEET}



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

def read_xio_times(src):
    """The "Time (s)" column of an x-io CSV, s."""
    with open(need_file(src)) as f:
        header = [h.strip().strip('"').lower() for h in f.readline().strip().split(",")]
    if XIO_TIME_COLUMN.lower() not in header:
        raise Failure(f"{src}: missing column {XIO_TIME_COLUMN}")
    col = header.index(XIO_TIME_COLUMN.lower())
    try:
        t = np.loadtxt(src, delimiter=",", skiprows=1, usecols=[col], ndmin=1)
    except ValueError as e:
        raise Failure(f"{src}: not a table of numbers: {e}")
    if t.size == 0:
        raise Failure(f"{src}: no data rows")
    return t


def xio_jobs(ctx, args):
    jobs = {}
    for key, name in XIO_WALKS:
        src = need_file(os.path.join(args.xio_dir, name))
        traj = os.path.join(ctx["workdir"], f"{key}_trajectory.csv")
        jobs[key] = (run_recording, ctx, "xio", src, key, None, False, ["--trajectory", traj])
    return jobs


def score_xio(args, ctx, key, name, run):
    src = os.path.join(args.xio_dir, name)
    traj_path = os.path.join(ctx["workdir"], f"{key}_trajectory.csv")
    t = read_xio_times(src)
    dt = np.diff(t)
    strides, summary = run["strides"], run["summary"]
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
        "counts": stride_counts([strides], [summary]),
    }
    return res, {"summary": summary, "strides": strides, "traj": traj, "source": src}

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


# ----------------------------------------------------------------------------- ipol-gait

def ipol_trials(d):
    """[(subject, trial, meta, {side: path})] sorted by subject and trial."""
    out = []
    if not os.path.isdir(d):
        raise Failure(f"{d}: not found")
    for name in os.listdir(d):
        m = re.fullmatch(r"(\d+)-(\d+)\.json", name)
        if not m:
            continue
        path = os.path.join(d, name)
        try:
            with open(path) as f:
                meta = json.load(f)
        except json.JSONDecodeError as e:
            raise Failure(f"{path}:{e.lineno}: not JSON: {e.msg}")
        for k in ("TrialBoundaries", "UTurnBoundaries", "LeftFootEvents", "RightFootEvents"):
            if k not in meta:
                raise Failure(f"{path}: no {k}")
        files = {side: need_file(os.path.join(d, f"{m.group(1)}-{m.group(2)}_{suffix}.txt"))
                 for suffix, side in IPOL_SIDES}
        out.append((int(m.group(1)), int(m.group(2)), meta, files))
    if not out:
        raise Failure(f"{d}: no S-T.json trials")
    return sorted(out, key=lambda x: (x[0], x[1]))


def ipol_jobs(ctx, trials):
    return {("ipol", s, t, side): (run_recording, ctx, "ipol", files[side], f"ipol_{s}-{t}_{side}")
            for s, t, _, files in trials for side in files}


def motion_mid(s):
    return (s["t_heel_off_s"] + s["t_end_s"]) / 2.0


def score_ipol_foot(meta, side, strides, tol, rate=100.0):
    """One foot recording of one trial against its annotated steps (rules: the docstring)."""
    steps = [(fo / rate, fs / rate) for fo, fs in meta[f"{side}FootEvents"]]
    tb0, tb1 = (x / rate for x in meta["TrialBoundaries"])
    u0, u1 = (x / rate for x in meta["UTurnBoundaries"])
    mids = [motion_mid(s) for s in strides]
    pairs = sorted((abs(mj - (fo + fs) / 2), i, j) for i, (fo, fs) in enumerate(steps)
                   for j, mj in enumerate(mids) if fo - tol <= mj <= fs + tol)
    step_of, stride_of = {}, {}
    for _, i, j in pairs:
        if i not in step_of and j not in stride_of:
            step_of[i], stride_of[j] = j, i
    uturn = [u0 <= (fo + fs) / 2 <= u1 for fo, fs in steps]
    in_trial = [j in stride_of or tb0 - tol <= mj <= tb1 + tol for j, mj in enumerate(mids)]
    r = {"steps_straight": sum(not u for u in uturn), "steps_uturn": sum(uturn),
         "found_straight": sum(1 for i in step_of if not uturn[i]),
         "found_uturn": sum(1 for i in step_of if uturn[i]),
         "strides": len(strides), "valid": sum(1 for s in strides if s.get("valid")),
         "in_trial": sum(in_trial), "outside_trial": len(strides) - sum(in_trial),
         "in_trial_valid": sum(1 for j, s in enumerate(strides) if in_trial[j] and s.get("valid")),
         "matched": len(step_of),
         "matched_invalid_reasons": collections.Counter(),
         "stride_time_err_ms": [], "stride_time_source": collections.Counter(),
         "ic_err_ms": [], "fc_err_ms": []}
    r["in_trial_invalid"] = r["in_trial"] - r["in_trial_valid"]
    r["matched_invalid"] = 0
    for i, j in step_of.items():
        s = strides[j]
        if not s.get("valid"):
            r["matched_invalid"] += 1
            r["matched_invalid_reasons"].update(words(s.get("reason")) or ["?"])
        t_ic, t_fc = finite(s, "t_ic_s"), finite(s, "t_fc_s")
        if t_ic is not None:
            r["ic_err_ms"].append((t_ic - steps[i][1]) * 1000.0)
        if t_fc is not None:
            r["fc_err_ms"].append((t_fc - steps[i][0]) * 1000.0)
        if i + 1 in step_of:
            a, b = s, strides[step_of[i + 1]]
            ia, ib = finite(a, "t_ic_s"), finite(b, "t_ic_s")
            if ia is not None and ib is not None:
                est, src = ib - ia, "t_ic_s"
            else:  # the foot-flat onsets that follow the two foot strikes
                est, src = b["t_end_s"] - a["t_end_s"], "t_end_s"
            r["stride_time_source"][src] += 1
            r["stride_time_err_ms"].append((est - (steps[i + 1][1] - steps[i][1])) * 1000.0)
    r["legs_m"] = [sum(s["length_m"] for s, mj in zip(strides, mids)
                       if s.get("valid") and lo <= mj <= hi) for lo, hi in ((tb0, u0), (u1, tb1))]
    # The whole recording: the feet stand side by side before and after the trial, so only
    # over all of it must they have walked the same distance.
    r["walked_m"] = sum(s["length_m"] for s in strides if s.get("valid"))
    r["uturn_heading_deg"] = sum(s.get("heading_change_deg") or 0.0 for s, mj in zip(strides, mids)
                                 if u0 - IPOL_UTURN_MARGIN_S <= mj <= u1 + IPOL_UTURN_MARGIN_S)
    return r


def pct(a, b):
    return 100.0 * a / b if b else None


def ms_stats(e):
    e = np.asarray(e, dtype=float)
    if e.size == 0:
        return {"n": 0, "mean_ms": None, "sd_ms": None, "mae_ms": None}
    return {"n": int(e.size), "mean_ms": float(e.mean()),
            "sd_ms": float(e.std(ddof=1)) if e.size > 1 else 0.0,
            "mae_ms": float(np.abs(e).mean())}


def quantile(x, q):
    return float(np.percentile(x, q)) if len(x) else None


def aggregate_ipol(recs):
    """The ipol figures over recs: [(subject, trial, {side: score})]."""
    feet = [(s, t, side, r) for s, t, byside in recs for side, r in byside.items()]
    tot = collections.Counter()
    for *_, r in feet:
        for k in ("steps_straight", "steps_uturn", "found_straight", "found_uturn", "strides",
                  "valid", "in_trial", "outside_trial", "in_trial_valid", "in_trial_invalid",
                  "matched", "matched_invalid"):
            tot[k] += r[k]
    reasons, sources = collections.Counter(), collections.Counter()
    st, ic, fc = [], [], []
    for *_, r in feet:
        reasons.update(r["matched_invalid_reasons"])
        sources.update(r["stride_time_source"])
        st += r["stride_time_err_ms"]
        ic += r["ic_err_ms"]
        fc += r["fc_err_ms"]
    legs = [leg for *_, r in feet for leg in r["legs_m"]]
    lr = []
    for _, _, byside in recs:
        if "Left" in byside and "Right" in byside:
            for a, b in zip(byside["Left"]["legs_m"], byside["Right"]["legs_m"]):
                if a + b > 0:
                    lr.append(100.0 * abs(a - b) / ((a + b) / 2))
    lr_trial = []
    for _, _, byside in recs:
        if "Left" in byside and "Right" in byside:
            a, b = byside["Left"]["walked_m"], byside["Right"]["walked_m"]
            if a + b > 0:
                lr_trial.append(100.0 * abs(a - b) / ((a + b) / 2))
    turn_err = [abs(abs(r["uturn_heading_deg"]) - 180.0) for *_, r in feet]
    steps = tot["steps_straight"] + tot["steps_uturn"]
    found = tot["found_straight"] + tot["found_uturn"]
    src = ("t_ic_s" if sources and not sources["t_end_s"] else
           "t_end_s" if sources and not sources["t_ic_s"] else
           "mixed" if sources else None)
    st_stats = ms_stats(st)
    return {
        "recordings": len(feet),
        "no_stride_recordings": sum(1 for *_, r in feet if r["strides"] == 0),
        "no_valid_recordings": sum(1 for *_, r in feet if r["valid"] == 0),
        "no_stride_names": [f"{s}-{t} {side.lower()}" for s, t, side, r in feet
                            if r["strides"] == 0],
        "no_valid_names": [f"{s}-{t} {side.lower()}" for s, t, side, r in feet
                           if r["valid"] == 0 and r["strides"] > 0],
        "steps": steps, "steps_found": found, "steps_found_pct": pct(found, steps),
        "steps_straight": tot["steps_straight"], "found_straight": tot["found_straight"],
        "steps_found_straight_pct": pct(tot["found_straight"], tot["steps_straight"]),
        "steps_uturn": tot["steps_uturn"], "found_uturn": tot["found_uturn"],
        "steps_found_uturn_pct": pct(tot["found_uturn"], tot["steps_uturn"]),
        "strides": tot["strides"], "valid": tot["valid"], "invalid": tot["strides"] - tot["valid"],
        "strides_in_trial": tot["in_trial"], "strides_outside_trial": tot["outside_trial"],
        "in_trial_valid": tot["in_trial_valid"], "in_trial_invalid": tot["in_trial_invalid"],
        "matched": tot["matched"], "unmatched_in_trial": tot["in_trial"] - tot["matched"],
        "matched_invalid": tot["matched_invalid"],
        "matched_invalid_reasons": dict(sorted(reasons.items())),
        "precision_pct": pct(tot["matched"], tot["in_trial"]),
        "stride_time_pairs": st_stats["n"], "stride_time_source": src,
        "stride_time_source_counts": dict(sorted(sources.items())),
        "stride_time_mae_ms": st_stats["mae_ms"], "stride_time_mean_ms": st_stats["mean_ms"],
        "stride_time_median_abs_ms": quantile(np.abs(st), 50),
        "ic": ms_stats(ic), "fc": ms_stats(fc),
        "legs": len(legs), "legs_median_m": quantile(legs, 50), "legs_p5_m": quantile(legs, 5),
        "legs_min_m": float(min(legs)) if legs else None,
        "legs_below_8m": sum(1 for x in legs if x < IPOL_SHORT_LEG_M),
        "lr_pairs": len(lr), "lr_diff_median_pct": quantile(lr, 50),
        "lr_diff_p95_pct": quantile(lr, 95),
        "lr_trial_pairs": len(lr_trial), "lr_trial_median_pct": quantile(lr_trial, 50),
        "lr_trial_p95_pct": quantile(lr_trial, 95),
        "uturns": len(turn_err), "uturn_heading_median_err_deg": quantile(turn_err, 50),
        "uturn_heading_p95_err_deg": quantile(turn_err, 95),
        "_legs": legs, "_lr": lr, "_turn_err": turn_err, "_ic": ic, "_fc": fc, "_st": st,
    }


def evaluate_ipol(args, trials, runs):
    recs = []
    for s, t, meta, files in trials:
        byside = {side: score_ipol_foot(meta, side, runs[("ipol", s, t, side)]["strides"],
                                        args.ipol_tolerance) for side in files}
        recs.append((s, t, byside))
    res = aggregate_ipol(recs)
    res["subjects"] = {}
    for subj in sorted({s for s, _, _ in recs}):
        sub = aggregate_ipol([r for r in recs if r[0] == subj])
        res["subjects"][str(subj)] = {k: v for k, v in sub.items() if not k.startswith("_")
                                      and k not in ("no_stride_names", "no_valid_names")}
    keys = [k for k in runs if k[0] == "ipol"]
    res["counts"] = stride_counts([runs[k]["strides"] for k in keys],
                                  [runs[k]["summary"] for k in keys])
    det = {"private": {k: res.pop(k) for k in [k for k in res if k.startswith("_")]},
           "runs": len(keys)}
    return res, det


def report_ipol(r, det, args):
    out = ["## ipol-gait: 13 subjects, 76 trials, both feet (Xsens MTw, 100 Hz), annotated steps",
           "",
           f"- {det['runs']} recordings, each `gaitd-offline --input F "
           f"{' '.join(UNIT_ARGS['ipol'])}` (the original, read by gaitd-offline), "
           "time = PacketCounter / 100 s"]
    out += [f"- matching window: [foot_off − {args.ipol_tolerance:g} s, foot_strike + "
            f"{args.ipol_tolerance:g} s] around the stride's motion midpoint", ""]
    reasons = ", ".join(f"{k} {v}" for k, v in r["matched_invalid_reasons"].items()) or "none"
    rows = [
        ["recordings (foot × trial)", r["recordings"]],
        ["recordings with no stride / with no valid stride",
         f"{r['no_stride_recordings']} / {r['no_valid_recordings']}"
         + (f" ({', '.join(r['no_stride_names'] + r['no_valid_names'])})"
            if r["no_stride_names"] or r["no_valid_names"] else "")],
        ["annotated steps: found / all", f"{r['steps_found']} / {r['steps']} "
                                         f"({fmt(r['steps_found_pct'], '.2f')} %)"],
        ["— straight", f"{r['found_straight']} / {r['steps_straight']} "
                       f"({fmt(r['steps_found_straight_pct'], '.2f')} %)"],
        ["— U-turn", f"{r['found_uturn']} / {r['steps_uturn']} "
                     f"({fmt(r['steps_found_uturn_pct'], '.2f')} %)"],
        ["strides: all (valid / invalid)", f"{r['strides']} ({r['valid']} / {r['invalid']})"],
        ["strides in the trial (valid / invalid)",
         f"{r['strides_in_trial']} ({r['in_trial_valid']} / {r['in_trial_invalid']})"],
        ["strides outside the trial (standing; not errors)", r["strides_outside_trial"]],
        ["precision: matched / strides in the trial",
         f"{r['matched']} / {r['strides_in_trial']} ({fmt(r['precision_pct'], '.2f')} %); "
         f"{r['unmatched_in_trial']} extra"],
        ["matched strides that are invalid", f"{r['matched_invalid']} ({reasons})"],
        ["stride time: MAE (mean; median \\|error\\|), ms, pairs, from",
         f"{fmt(r['stride_time_mae_ms'])} ({fmt(r['stride_time_mean_ms'], '+.1f')}; "
         f"{fmt(r['stride_time_median_abs_ms'])}), "
         f"{r['stride_time_pairs']} pairs, "
         + (", ".join(f"{k} {v}" for k, v in r["stride_time_source_counts"].items()) or "—")],
    ]
    for name, key, ev in (("IC (t_ic_s − foot_strike)", "ic", "t_ic_s"),
                          ("FC (t_fc_s − foot_off)", "fc", "t_fc_s")):
        e = r[key]
        rows.append([f"{name}: bias / SD / MAE, ms",
                     f"{fmt(e['mean_ms'], '+.1f')} / {fmt(e['sd_ms'])} / {fmt(e['mae_ms'])}"
                     + (f" (n = {e['n']})" if e["n"] else f" (no stride has a finite {ev})")])
    rows += [
        ["10 m legs: median / 5th percentile / min, m",
         f"{fmt(r['legs_median_m'], '.2f')} / {fmt(r['legs_p5_m'], '.2f')} / "
         f"{fmt(r['legs_min_m'], '.2f')} (n = {r['legs']})"],
        [f"legs below {IPOL_SHORT_LEG_M:g} m", r["legs_below_8m"]],
        ["left vs right over the trial, \\|L−R\\| / mean: median / 95th percentile, %",
         f"{fmt(r['lr_trial_median_pct'], '.2f')} / {fmt(r['lr_trial_p95_pct'], '.2f')} "
         f"(n = {r['lr_trial_pairs']})"],
        ["left vs right per leg, \\|L−R\\| / mean: median / 95th percentile, %",
         f"{fmt(r['lr_diff_median_pct'], '.2f')} / {fmt(r['lr_diff_p95_pct'], '.2f')} "
         f"(n = {r['lr_pairs']})"],
        ["U-turn heading error \\|\\|Σ\\| − 180°\\|: median / 95th percentile, °",
         f"{fmt(r['uturn_heading_median_err_deg'])} / {fmt(r['uturn_heading_p95_err_deg'])} "
         f"(n = {r['uturns']})"],
    ]
    out += [md_table(["figure", "value"], rows), ""]
    srows = []
    for subj, x in r["subjects"].items():
        srows.append([subj, x["recordings"],
                      f"{x['steps_found']} / {x['steps']} ({fmt(x['steps_found_pct'], '.1f')})",
                      fmt(x["steps_found_straight_pct"], ".1f"),
                      fmt(x["steps_found_uturn_pct"], ".1f"),
                      f"{fmt(x['precision_pct'], '.1f')}", x["matched_invalid"],
                      fmt(x["stride_time_mae_ms"]), fmt(x["legs_median_m"], ".2f"),
                      fmt(x["legs_min_m"], ".2f"), fmt(x["lr_diff_median_pct"], ".2f"),
                      fmt(x["uturn_heading_median_err_deg"])])
    out += ["### Per subject", "",
            md_table(["subject", "recordings", "steps found (%)", "straight %", "U-turn %",
                      "precision %", "matched invalid", "stride time MAE ms",
                      "leg median m", "leg min m", "L/R median %", "U-turn error median °"],
                     srows), ""]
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

def write_gaitmap_plots(d, gdet, summary, plt):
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


def write_plots(d, gdet, xdets, summary):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    os.makedirs(d, exist_ok=True)
    if gdet is not None:
        write_gaitmap_plots(d, gdet, summary, plt)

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


# ----------------------------------------------------------------------------- goals and counts

def verdict(ok):
    return "—" if ok is None else ("met" if ok else "**not met**")


def report_goals(s):
    """The summary of every corpus against the goals of issue 26 (the top of the report)."""
    rows = []

    def add(corpus, figure, value, goal="", ok=None):
        rows.append([corpus, figure, value, goal, verdict(ok) if goal else ""])

    def le(v, lim):
        return None if v is None else v <= lim

    def ge(v, lim):
        return None if v is None else v >= lim

    if "gaitmap" in s:
        g = s["gaitmap"]
        add("gaitmap", "reference strides matched", f"{g['matched']} / {g['reference']}",
            f"{g['reference']} / {g['reference']}", g["matched"] == g["reference"])
        add("gaitmap", "extra strides during walking / outside (standing)",
            f"{g['extra_walking']} / {g['extra_outside']}", "0 during walking",
            g["extra_walking"] == 0)
        add("gaitmap", "stride length MAE, cm", fmt(g["mae_cm"], ".2f"), "≤ 1.9",
            le(g["mae_cm"], 1.9))
        add("gaitmap", "stride length bias / SD, cm",
            f"{fmt(g['mean_cm'], '+.2f')} / {fmt(g['sd_cm'], '.2f')}")
        add("gaitmap", "matched strides that are invalid", g["invalid_matched"])
    for key, label, goal in (("xio_short", "x-io short", 42.0), ("xio_long", "x-io long", 447.0)):
        if key in s:
            x = s[key]
            add(label, "strides (invalid)", f"{x['strides']} ({x['invalid']})")
            add(label, "final position error, mm", fmt(x["final_error_mm"], ".1f"),
                f"≤ {goal:.0f}", le(x["final_error_mm"], goal))
    if "ipol" in s:
        p = s["ipol"]
        add("ipol-gait", "recordings with no stride / no valid stride",
            f"{p['no_stride_recordings']} / {p['no_valid_recordings']} of {p['recordings']}",
            "0 with no stride", p["no_stride_recordings"] == 0)
        add("ipol-gait", "steps found, straight",
            f"{fmt(p['steps_found_straight_pct'], '.2f')} % ({p['found_straight']} / "
            f"{p['steps_straight']})", "≥ 99.5 %", ge(p["steps_found_straight_pct"], 99.5))
        add("ipol-gait", "steps found, U-turn",
            f"{fmt(p['steps_found_uturn_pct'], '.2f')} % ({p['found_uturn']} / "
            f"{p['steps_uturn']})", "≥ 97 %", ge(p["steps_found_uturn_pct"], 97.0))
        add("ipol-gait", "precision (matched / strides in the trial)",
            f"{fmt(p['precision_pct'], '.2f')} % ({p['matched']} / {p['strides_in_trial']})",
            "≥ 99.5 %", ge(p["precision_pct"], 99.5))
        add("ipol-gait", "strides in the trial valid / invalid; matched invalid; outside",
            f"{p['in_trial_valid']} / {p['in_trial_invalid']}; {p['matched_invalid']}; "
            f"{p['strides_outside_trial']}")
        add("ipol-gait", f"stride time MAE, ms (from {p['stride_time_source'] or '—'})",
            fmt(p["stride_time_mae_ms"]), "≤ 10", le(p["stride_time_mae_ms"], 10.0))
        for k, name in (("ic", "IC"), ("fc", "FC")):
            e = p[k]
            add("ipol-gait", f"{name} timing MAE (bias / SD), ms",
                f"{fmt(e['mae_ms'])} ({fmt(e['mean_ms'], '+.1f')} / {fmt(e['sd_ms'])})"
                if e["n"] else "—", "≤ 20", le(e["mae_ms"], 20.0))
        add("ipol-gait", "left vs right over the trial: median / 95th percentile, %",
            f"{fmt(p['lr_trial_median_pct'], '.2f')} / {fmt(p['lr_trial_p95_pct'], '.2f')}",
            "≤ 1.5 / ≤ 4",
            None if p["lr_trial_median_pct"] is None else
            p["lr_trial_median_pct"] <= 1.5 and p["lr_trial_p95_pct"] <= 4.0)
        add("ipol-gait", "left vs right per leg: median / 95th percentile, %",
            f"{fmt(p['lr_diff_median_pct'], '.2f')} / {fmt(p['lr_diff_p95_pct'], '.2f')}",
            "(a leg's end is no common moment)", None)
        add("ipol-gait", "10 m legs: median (5th percentile, min), m",
            f"{fmt(p['legs_median_m'], '.2f')} ({fmt(p['legs_p5_m'], '.2f')}, "
            f"{fmt(p['legs_min_m'], '.2f')})", "9.5–10.2",
            None if p["legs_median_m"] is None else 9.5 <= p["legs_median_m"] <= 10.2)
        add("ipol-gait", f"legs below {IPOL_SHORT_LEG_M:g} m", f"{p['legs_below_8m']} of "
            f"{p['legs']}", "0", p["legs_below_8m"] == 0)
        add("ipol-gait", "U-turn heading error: median (95th percentile), °",
            f"{fmt(p['uturn_heading_median_err_deg'])} "
            f"({fmt(p['uturn_heading_p95_err_deg'])})", "≤ 4",
            le(p["uturn_heading_median_err_deg"], 4.0))
    return "\n".join(["## Summary: every corpus against the goals (issue 26)", "",
                      md_table(["corpus", "figure", "measured", "goal", ""], rows), ""])


def report_counts(s):
    """Why strides are invalid: the stride JSON's counts and the summary lines' counters."""
    rows = []
    for key, label in (("gaitmap", "gaitmap"), ("xio_short", "x-io short"),
                       ("xio_long", "x-io long"), ("ipol", "ipol-gait")):
        if key not in s:
            continue
        c = s[key]["counts"]
        rows.append([label, c["strides"], c["valid"], c["invalid"],
                     ", ".join(f"{k} {v}" for k, v in c["reasons"].items()) or "—",
                     ", ".join(f"{k} {v}" for k, v in c["notes"].items()) or "—",
                     fmt(c["samples_lost"], "d"),
                     ", ".join(f"{k}={v}" for k, v in c["counters"].items()) or "—"])
    return "\n".join(["## Strides and their reasons, per corpus", "",
                      "Reasons: the words of `reason` over the invalid strides (a stride may "
                      "have several); counters: gaitd-offline's summary lines, summed.", "",
                      md_table(["corpus", "strides", "valid", "invalid", "reasons", "notes",
                                "samples lost", "summary counters"], rows), ""])


# ----------------------------------------------------------------------------- limits

# What --write-limits writes: (section, figure, which limit, slack). The figure is a key of
# the summary (--json); "a.b" is b inside a. Slack:
#   ("count", k, rel)      an integer, worse by max(k, ceil(rel * value))
#   ("rel", rel, least, d) worse by max(rel * |value|, least), rounded outward to d decimals
#   ("steps", k, of, d)    a percentage of the count `of`: worse by k of them (100 k / of %)
#   ("abs", a, d)          worse by a
# "abs_max" limits |value|. A figure that is not measured (None) gets no limit.
LIMIT_SPEC = [
    ("gaitmap", "matched", "min", ("count", 0, 0.0)),
    ("gaitmap", "extra_walking", "max", ("count", 0, 0.0)),
    ("gaitmap", "mae_cm", "max", ("rel", 0.10, 0.1, 1)),
    ("gaitmap", "mean_cm", "abs_max", ("rel", 0.10, 0.3, 1)),
    ("gaitmap", "sd_cm", "max", ("rel", 0.10, 0.1, 1)),
    ("gaitmap", "early.n", "min", ("count", 2, 0.0)),
    ("gaitmap", "early.mae_cm", "max", ("rel", 0.10, 0.1, 1)),
    ("xio_short", "strides", "min", ("count", 1, 0.1)),
    ("xio_short", "final_error_mm", "max", ("rel", 0.10, 2.0, 0)),
    ("xio_long", "strides", "min", ("count", 1, 0.1)),
    ("xio_long", "final_error_mm", "max", ("rel", 0.10, 2.0, 0)),
    ("ipol", "no_stride_recordings", "max", ("count", 1, 0.1)),
    ("ipol", "no_valid_recordings", "max", ("count", 2, 0.1)),
    ("ipol", "steps_found_straight_pct", "min", ("steps", 3, "steps_straight", 2)),
    ("ipol", "steps_found_uturn_pct", "min", ("steps", 3, "steps_uturn", 2)),
    ("ipol", "precision_pct", "min", ("steps", 3, "strides_in_trial", 2)),
    ("ipol", "stride_time_mae_ms", "max", ("rel", 0.10, 0.5, 1)),
    ("ipol", "ic.mae_ms", "max", ("rel", 0.10, 1.0, 1)),
    ("ipol", "fc.mae_ms", "max", ("rel", 0.10, 1.0, 1)),
    ("ipol", "legs_median_m", "min", ("abs", 0.3, 2)),
    ("ipol", "legs_median_m", "max", ("abs", 0.3, 2)),
    ("ipol", "legs_p5_m", "min", ("abs", 0.5, 2)),
    ("ipol", "legs_below_8m", "max", ("count", 2, 0.1)),
    ("ipol", "lr_diff_median_pct", "max", ("rel", 0.10, 0.2, 2)),
    ("ipol", "lr_diff_p95_pct", "max", ("rel", 0.10, 0.5, 2)),
    ("ipol", "lr_trial_median_pct", "max", ("rel", 0.10, 0.2, 2)),
    ("ipol", "lr_trial_p95_pct", "max", ("rel", 0.10, 0.5, 2)),
    ("ipol", "uturn_heading_median_err_deg", "max", ("rel", 0.10, 0.5, 1)),
    ("ipol", "uturn_heading_p95_err_deg", "max", ("rel", 0.10, 1.0, 1)),
]


def limit_value(value, side, slack, section):
    kind = slack[0]
    worse = -1.0 if side == "min" else 1.0
    if side == "abs_max":
        value = abs(value)
    if kind == "count":
        return int(value + worse * max(slack[1], math.ceil(slack[2] * value)))
    if kind == "rel":
        x, d = value + worse * max(slack[1] * abs(value), slack[2]), slack[3]
    elif kind == "steps":
        of = section.get(slack[2]) or 0
        x, d = value + worse * (100.0 * slack[1] / of if of else 0.0), slack[3]
    else:
        x, d = value + worse * slack[1], slack[2]
    f = 10.0 ** d
    x = (math.floor(x * f + 1e-9) if worse < 0 else math.ceil(x * f - 1e-9)) / f
    return int(x) if d == 0 else round(x, d)


def measured_limits(summary):
    out = {}
    for section, key, side, slack in LIMIT_SPEC:
        if section not in summary:
            continue
        *path, last = key.split(".")
        fig = summary[section]
        for p in path:
            fig = fig.get(p, {})
        value = fig.get(last)
        if value is None:
            continue
        limit = limit_value(value, side, slack, summary[section])
        if side == "min" and value >= 0 and limit <= 0:
            continue  # a figure that cannot be negative: no limit to fail
        dst = out.setdefault(section, {})
        for p in path:
            dst = dst.setdefault(p, {})
        dst[("abs_" + last + "_max") if side == "abs_max" else f"{last}_{side}"] = limit
    return out


def write_limits(path, summary, only):
    """Write the measured figures with their slack; the sections of corpora not run are
    kept from the file if it exists."""
    old = {}
    if os.path.exists(path):
        try:
            with open(path) as f:
                old = json.load(f)
        except (OSError, json.JSONDecodeError) as e:
            raise Failure(f"{path}: cannot keep its other sections: {e}")
    new = {"_comment": "Written by scripts/accuracy.py --write-limits (the measured figures, "
                       "each made worse by the slack of LIMIT_SPEC in the script); checked by "
                       "--check, see docs/accuracy.md."}
    measured = measured_limits(summary)
    for section in ("gaitmap", "xio_short", "xio_long", "ipol"):
        if SECTION_CORPUS[section] in only:
            if section in measured:
                new[section] = measured[section]
        elif section in old:
            new[section] = old[section]
    with open(path, "w") as f:
        json.dump(new, f, indent=2)
        f.write("\n")


def check_limits(path, summary, only=CORPORA):
    """Violations as messages; raises Failure for an unreadable file or unknown keys.
    Keys starting with "_" are comments; sections of corpora not in `only` are skipped."""
    try:
        with open(path) as f:
            limits = json.load(f)
    except OSError as e:
        raise Failure(f"{path}: {e.strerror}")
    except json.JSONDecodeError as e:
        raise Failure(f"{path}:{e.lineno}: not JSON: {e.msg}")
    if not isinstance(limits, dict):
        raise Failure(f"{path}: not a JSON object")
    limits = {k: v for k, v in limits.items()
              if not k.startswith("_") and SECTION_CORPUS.get(k, k) in only}
    unknown, violations = [], []

    def walk(lim, fig, prefix):
        if not isinstance(lim, dict):
            unknown.append(prefix.rstrip(".") + " (not an object)")
            return
        for k, v in lim.items():
            if k.startswith("_"):
                continue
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


# ----------------------------------------------------------------------------- the gap experiment

def gap_mask(n, frac, rng, keep):
    """Samples to drop: bursts of 1..10 (uniform) at uniform starts, never in the first or
    last `keep` samples, until round(frac * n) are dropped (bursts may touch)."""
    drop = np.zeros(n, dtype=bool)
    target = int(round(frac * n))
    lo, hi = keep, n - keep
    if hi - lo < 10 + target:
        raise Failure(f"a recording of {n} samples is too short to drop {frac:.0%}")
    count = 0
    while count < target:
        length = int(rng.integers(1, 11))
        start = int(rng.integers(lo, hi - length + 1))
        count += int(np.count_nonzero(~drop[start:start + length]))
        drop[start:start + length] = True
    return drop


def longest_run(mask):
    best = cur = 0
    for x in mask:
        cur = cur + 1 if x else 0
        best = max(best, cur)
    return best


def gap_bursts(drop):
    """(first, end) of each run of dropped samples: drop[first:end] all True."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], drop.astype(np.int8), [0]])))
    return list(zip(edges[0::2], edges[1::2]))


def fill_gaps(t, y, drop, mode, period_ends=()):
    """Y (n x 6: gyro, acc) with its dropped samples reconstructed as --gap-fill MODE says
    (the module's help). The bursts never touch either end of the recording (gap_mask)."""
    out = y.copy()
    kept = np.flatnonzero(~drop)
    scale = np.array([1 / 100.0] * 3 + [1 / 10.0] * 3)
    for j, e in gap_bursts(drop):
        a, b = j - 1, e  # the kept samples around the gap
        s = ((t[j:e] - t[a]) / (t[b] - t[a]))[:, None]
        line = out[a] + s * (out[b] - out[a])
        if mode == "cubic":
            i = np.searchsorted(kept, a)  # kept[i] == a, kept[i + 1] == b
            aa, bb = kept[max(i - 1, 0)], kept[min(i + 2, kept.size - 1)]
            m0 = (out[b] - out[aa]) / (t[b] - t[aa])
            m1 = (out[bb] - out[a]) / (t[bb] - t[a])
            h = t[b] - t[a]
            out[j:e] = ((2 * s**3 - 3 * s**2 + 1) * out[a] + (s**3 - 2 * s**2 + s) * h * m0
                        + (3 * s**2 - 2 * s**3) * out[b] + (s**3 - s**2) * h * m1)
        elif mode == "true-rate":
            out[j:e, 3:] = line[:, 3:]
        elif mode == "true-force":
            out[j:e, :3] = line[:, :3]
        elif mode == "previous-cycle":
            past = [x for x in period_ends if x < t[a]]
            period = past[-1] - past[-2] if len(past) >= 2 else 0.0
            lo = int(0.85 * period * GAITMAP_RATE_HZ)
            hi = int(1.15 * period * GAITMAP_RATE_HZ)
            fit = list(range(a - 9, a + 1)) + [b]
            best = None
            for tau in range(max(lo, 1), hi + 1):
                if a - 9 - tau < 0:
                    break
                cost = float(np.sum(((out[fit] - out[[k - tau for k in fit]]) * scale) ** 2))
                if best is None or cost < best[0]:
                    best = (cost, tau)
            if best is None:
                out[j:e] = line
            else:
                cyc = out[j - best[1] - 1:e - best[1] + 1]
                ra, rb = out[a] - cyc[0], out[b] - cyc[-1]
                out[j:e] = cyc[1:-1] + ra + s * (rb - ra)
        else:
            out[j:e] = line
    return out


def write_gap_recording(path, imu, foot, drop, loss_pct, seed, fill="none", period_ends=()):
    """Test data for the gap experiment: gaitmap's FOOT in gaitd's own CSV with a time column
    (time_s = sample index / 204.8 Hz; deg/s, m/s2) and the samples of DROP left out, or
    reconstructed as FILL says (fill_gaps)."""
    t = imu["index"] / GAITMAP_RATE_HZ
    y = np.column_stack([imu[(foot, a)] for a in AXES])
    if fill != "none":
        y = fill_gaps(t, y, drop, fill, period_ends)
        drop = np.zeros_like(drop)
    table = np.column_stack([t, y])
    with open(path, "w") as f:
        f.write(GAP_CSV_HEADER + "\n")
        f.write(f"# gaitmap imu_sample {foot}: time_s = index / 204.8 Hz, {loss_pct:g} % of "
                f"the samples dropped (seed {seed}, --gap-fill {fill}); gyro deg/s, "
                f"acc m/s^2\n")
        for row in table[~drop]:
            f.write(",".join(repr(float(v)) for v in row) + "\n")


def gap_run(ctx, gref, loss_pct, seed, foot, fill="none", period_ends=()):
    """Write gaitmap's FOOT with loss_pct % of its samples dropped; run gaitd-offline on it."""
    imu = gref["imu"]
    n = imu["index"].size
    keep = math.ceil(GAITMAP_RATE_HZ)  # one second
    foot_no = FEET.index(foot)
    rng = np.random.default_rng([seed, int(round(loss_pct * 1000)), foot_no])
    drop = (gap_mask(n, loss_pct / 100.0, rng, keep) if loss_pct > 0
            else np.zeros(n, dtype=bool))
    tag = f"gaps_{loss_pct:g}_{seed}_{foot}"
    path = os.path.join(ctx["workdir"], tag + ".csv")
    write_gap_recording(path, imu, foot, drop, loss_pct, seed, fill, period_ends)
    strides, _, summary = run_gaitd(
        ctx["binary"], ["--input", path, "--gyro-unit", "deg/s", "--accel-unit", "m/s2"],
        ctx["passthrough"], os.path.join(ctx["workdir"], tag + "_strides.jsonl"), path)
    return {"strides": strides, "early": [], "summary": summary.replace(ctx["workdir"] + os.sep, ""),
            "dropped": int(drop.sum()), "samples": n,
            "longest_gap_ms": (longest_run(drop) + 1) * 1000.0 / GAITMAP_RATE_HZ if drop.any()
            else 1000.0 / GAITMAP_RATE_HZ}


def evaluate_gaps(args, ctx):
    gref = gaitmap_reference(args)
    cases = [(0.0, 0)] + [(r, s) for r in args.gap_rates for s in range(1, args.gap_seeds + 1)]
    # The lossless runs first: previous-cycle takes its periods from their strides.
    runs = run_all(ctx, {(0.0, 0, foot): (gap_run, ctx, gref, 0.0, 0, foot) for foot in FEET})
    ends = {foot: [st["t_end_s"] for st in runs[(0.0, 0, foot)]["strides"]] for foot in FEET}
    runs.update(run_all(ctx, {(r, s, foot): (gap_run, ctx, gref, r, s, foot, args.gap_fill,
                                             ends[foot])
                              for r, s in cases[1:] for foot in FEET}))
    has_fields = any("notes" in st or "samples_lost" in st
                     for run in runs.values() for st in run["strides"])
    rows = []
    for r, s in cases:
        byfoot = {foot: runs[(r, s, foot)] for foot in FEET}
        g, det = score_gaitmap(args, gref, byfoot)
        counts = g["counts"]
        reasons = collections.Counter()
        for row in det["invalid"]:
            reasons.update(words(row["reason"]) or ["?"])
        rows.append({
            "loss_pct": r, "seed": s,
            "dropped_pct": {FOOT_SHORT[f]: 100.0 * byfoot[f]["dropped"] / byfoot[f]["samples"]
                            for f in FEET},
            "longest_gap_ms": max(byfoot[f]["longest_gap_ms"] for f in FEET),
            "matched": g["matched"], "reference": g["reference"],
            "extra_walking": g["extra_walking"],
            "mae_cm": g["mae_cm"], "mean_cm": g["mean_cm"],
            "valid_mae_cm": g["valid_only"]["mae_cm"], "valid_n": g["valid_only"]["n"],
            "invalid_matched": g["invalid_matched"],
            "invalid_reasons": dict(sorted(reasons.items())),
            "gap_noted": counts["notes"].get("gap", 0) if has_fields else None,
            "gap_noted_matched": g["gap_noted_matched"] if has_fields else None,
            "samples_lost": counts["samples_lost"],
            "counters": counts["counters"],
        })
    base = rows[0]["mae_cm"]
    for row in rows:
        row["delta_mae_cm"] = (row["mae_cm"] - base
                               if row["mae_cm"] is not None and base is not None else None)
    return rows


def report_gaps(rows, args):
    out = ["## The gap experiment: gaitmap with samples dropped", "",
           "Both feet, time column = sample index / 204.8 s, `gaitd-offline --input F "
           "--gyro-unit deg/s --accel-unit m/s2` (time from the column), scored against motion "
           "capture as the gaitmap evaluation. Bursts of 1–10 samples, independent per foot; "
           "ΔMAE against the 0 % row; MAE over every matched stride, valid or not. "
           + ("The dropped samples are left out (gaitd bridges the gaps)."
              if args.gap_fill == "none" else
              f"The dropped samples are written back reconstructed (`--gap-fill "
              f"{args.gap_fill}`), so gaitd sees no gap."), ""]
    t = []
    for r in rows:
        t.append([f"{r['loss_pct']:g}", r["seed"] or "—",
                  f"{r['dropped_pct']['left']:.2f} / {r['dropped_pct']['right']:.2f}",
                  f"{r['longest_gap_ms']:.0f}", f"{r['matched']} / {r['reference']}",
                  fmt(r["mae_cm"], ".2f"), fmt(r["mean_cm"], "+.2f"),
                  fmt(r["delta_mae_cm"], "+.2f"),
                  f"{fmt(r['valid_mae_cm'], '.2f')} ({r['valid_n']})",
                  f"{r['invalid_matched']}"
                  + (f" ({', '.join(f'{k} {v}' for k, v in r['invalid_reasons'].items())})"
                     if r["invalid_reasons"] else ""),
                  "—" if r["gap_noted"] is None else f"{r['gap_noted']} ({r['gap_noted_matched']})",
                  fmt(r["samples_lost"], "d")])
    out += [md_table(["loss %", "seed", "dropped % (L / R)", "longest time step ms", "matched",
                      "MAE cm", "bias cm", "ΔMAE cm", "MAE valid only cm (n)",
                      "invalid matched (reasons)", "strides noted gap (matched)",
                      "samples_lost"], t), ""]
    per = []
    for rate in args.gap_rates:
        d = [r["delta_mae_cm"] for r in rows if r["loss_pct"] == rate
             and r["delta_mae_cm"] is not None]
        worst = max(d, key=abs) if d else None
        per.append([f"{rate:g}", fmt(float(np.mean(d)) if d else None, "+.2f"),
                    fmt(worst, "+.2f"),
                    ("≤ 0.3: " + verdict(abs(worst) <= 0.3 if worst is not None else None))
                    if rate == 8 else ""])
    out += [md_table(["loss %", "mean ΔMAE cm", "worst ΔMAE cm", "goal"], per), ""]
    return "\n".join(out)

def write_ipol_plot(d, summary, det):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    os.makedirs(d, exist_ok=True)
    p, priv = summary["ipol"], det["private"]
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    ax = axes[0]
    ax.hist(priv["_legs"], bins=np.arange(0, 12.51, 0.25), color="tab:blue", zorder=1)
    ax.axvspan(9.5, 10.2, color="tab:green", alpha=0.25, zorder=0,
               label="goal: median 9.5–10.2 m")
    ax.axvline(IPOL_SHORT_LEG_M, color="tab:red", ls="--", lw=1, label="8 m")
    ax.set(xlabel="walked distance per 10 m leg and foot (m)", ylabel="legs",
           title=f"legs: median {fmt(p['legs_median_m'], '.2f')} m")
    ax.legend(fontsize=8)
    ax = axes[1]
    cap = 20.0  # larger differences are piled into the last bin
    ax.hist(np.minimum(priv["_lr"], cap), bins=np.arange(0, cap + 0.51, 0.5), color="tab:orange")
    ax.axvline(1.5, color="tab:green", ls="--", lw=1, label="goal median 1.5 %")
    ax.axvline(4.0, color="tab:green", ls=":", lw=1, label="goal 95th 4 %")
    ax.set(xlabel=f"|L − R| / mean per leg (%; the last bin: ≥ {cap:g})", ylabel="legs",
           title=f"left vs right: median {fmt(p['lr_diff_median_pct'], '.2f')} %")
    ax.legend(fontsize=8)
    ax = axes[2]
    cap = 30.0
    ax.hist(np.minimum(priv["_turn_err"], cap), bins=np.arange(0, cap + 1.01, 1.0),
            color="tab:purple")
    ax.axvline(4.0, color="tab:green", ls="--", lw=1, label="goal median 4°")
    ax.set(xlabel=f"U-turn heading error | |Σ| − 180° | (°; the last bin: ≥ {cap:g})",
           ylabel="U-turns (per foot)",
           title=f"U-turn: median {fmt(p['uturn_heading_median_err_deg'])}°")
    ax.legend(fontsize=8)
    fig.suptitle("ipol-gait: 13 subjects, 76 trials, both feet")
    fig.tight_layout()
    fig.savefig(os.path.join(d, "ipol_legs.png"), dpi=110)
    plt.close(fig)


# ----------------------------------------------------------------------------- main

def repo_commit():
    try:
        r = subprocess.run(["git", "-C", REPO, "rev-parse", "--short", "HEAD"],
                           capture_output=True, text=True, timeout=10)
        return r.stdout.strip() if r.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


def write_json(path, data):
    with open(path, "w") as f:
        json.dump(data, f, indent=2)
        f.write("\n")


def main(argv):
    args = parse_args(argv)
    dirs = {"gaitmap": args.gaitmap_dir, "xio": args.xio_dir, "ipol": args.ipol_dir}
    wanted = ["gaitmap"] if args.gaps else args.only
    if args.skip_missing:
        missing = [dirs[c] for c in wanted if not os.path.isdir(dirs[c])]
        if missing:
            print(f"{PROG}: skipped: no data folder {', '.join(missing)}", file=sys.stderr)
            return 77
    if args.keep:
        os.makedirs(args.keep, exist_ok=True)
    workdir = os.path.abspath(args.keep or tempfile.mkdtemp(prefix="gaitd_accuracy_"))
    started = time.monotonic()
    try:
        src, binary, help_text = snapshot_binary(args.binary, workdir, args.wait)
        require_reader(src, help_text)
        ctx = {"binary": binary, "workdir": workdir, "passthrough": args.passthrough,
               "jobs": args.jobs}
        built = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(os.path.getmtime(binary)))
        commit = repo_commit()
        head = (f"- gaitd-offline: `{src}` (built {built}; repository at "
                f"{commit or 'unknown commit'})\n"
                f"- estimator arguments for every run: `{' '.join(args.passthrough) or '(none)'}`"
                "\n")
        if args.gaps:
            rows = evaluate_gaps(args, ctx)
            print(f"# gaitd: the gap experiment\n\n{head}")
            print(report_gaps(rows, args))
            if args.json:
                write_json(args.json, {"gaps": rows, "gap_fill": args.gap_fill,
                                       "gaitd_offline": src,
                                       "passthrough": args.passthrough, "commit": commit})
            print(f"{PROG}: {len(rows) * len(FEET)} runs in "
                  f"{time.monotonic() - started:.1f} s", file=sys.stderr)
            return 0

        jobs, gref, trials = {}, None, None
        if "gaitmap" in args.only:
            gref = gaitmap_reference(args)
            jobs.update(gaitmap_jobs(ctx, gref))
        if "xio" in args.only:
            jobs.update(xio_jobs(ctx, args))
        if "ipol" in args.only:
            trials = ipol_trials(args.ipol_dir)
            jobs.update(ipol_jobs(ctx, trials))
        runs = run_all(ctx, jobs)

        summary, sections = {}, []
        gdet, xdets, idet = None, {}, None
        if gref is not None:
            summary["gaitmap"], gdet = score_gaitmap(
                args, gref, {f: runs[("gaitmap", f)] for f in FEET})
            sections.append(report_gaitmap(summary["gaitmap"], gdet, args))
        if "xio" in args.only:
            for key, name in XIO_WALKS:
                summary[key], xdets[key] = score_xio(args, ctx, key, name, runs[key])
                sections.append(report_xio(key, summary[key], xdets[key]))
        if trials is not None:
            summary["ipol"], idet = evaluate_ipol(args, trials, runs)
            sections.append(report_ipol(summary["ipol"], idet, args))
        print(f"# gaitd accuracy on recorded walks\n\n{head}")
        print(report_goals(summary))
        print(report_counts(summary))
        for text in sections:
            print(text)
        if all(k in summary for k in ("gaitmap", "xio_short", "xio_long")):
            print(report_summary(summary))
        summary["gaitd_offline"] = src
        summary["commit"] = commit
        summary["passthrough"] = args.passthrough
        summary["anchors"] = ANCHORS
        print(f"{PROG}: {len(jobs)} gaitd-offline runs, {time.monotonic() - started:.1f} s",
              file=sys.stderr)
        if args.json:
            write_json(args.json, summary)
        if args.plots:
            write_plots(args.plots, gdet, xdets, summary)
            if idet is not None:
                write_ipol_plot(args.plots, summary, idet)
        if args.write_limits:
            write_limits(args.write_limits, summary, args.only)
            print(f"{PROG}: wrote {args.write_limits}", file=sys.stderr)
        if args.check:
            violations = check_limits(args.check, summary, args.only)
            if violations:
                print(f"{PROG}: {len(violations)} limit(s) of {args.check} violated:",
                      file=sys.stderr)
                for v in violations:
                    print(f"  {v}", file=sys.stderr)
                return 1
            print(f"{PROG}: all limits of {args.check} met"
                  + ("" if set(args.only) == set(CORPORA)
                     else f" (checked: {', '.join(args.only)})"), file=sys.stderr)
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
