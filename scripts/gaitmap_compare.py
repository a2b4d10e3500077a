#!/usr/bin/env python3
"""Compare gaitd-offline's stride lengths with the motion-capture reference of the gaitmap
example recording (mad-lab-fau/gaitmap, example_data/, MIT licence).

The recording (imu_sample.csv) has two header rows (sensor name, axis), a sample-index
column, left and right foot interleaved by column, 204.8 Hz, accelerometer in m/s^2 and
gyroscope in deg/s, already in a foot frame. For each foot this script writes an offline CSV
(docs/offline-csv.md), runs

    gaitd-offline --input FOOT.csv --gyro-unit deg/s --accel-unit m/s2 --rate 204.8

reads the stride JSON lines and matches every reference stride of
derived_mocap_stride_length_per_stride.csv to one estimated stride.

Matching. A reference stride runs from one mid-stance (minimum velocity) to the next; a
gaitd stride runs from the onset of one foot-flat (t_start_s) to the onset of the next
(t_end_s), and its first foot-flat lasts until t_heel_off_s. The distance of a reference
border to a gaitd border is therefore measured to the foot-flat interval: 0 when the
reference border lies inside it, otherwise the distance to its nearer edge ([t_start_s,
t_heel_off_s] for the start; [t_end_s, heel-off of the following stride] for the end). A
reference stride is matched to the estimated stride with the smallest larger-of-the-two
distances, if that is within --tolerance (default 0.25 s) at both ends; each estimated stride
is used at most once (closest pairs first). Estimated strides matched to no reference
stride are "extra" (the reference does not cover the whole recording).

Needs Python 3 and numpy only. Example:
    python3 scripts/gaitmap_compare.py
    python3 scripts/gaitmap_compare.py --gaitd-offline build/dev/daemon/gaitd-offline -- --cycles 2
Arguments after "--" are passed on to gaitd-offline.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

try:
    import numpy as np
except ImportError:  # pragma: no cover
    sys.exit("gaitmap_compare.py: needs numpy (Debian: apt-get install python3-numpy; "
             "then run it with /usr/bin/python3)")

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DEFAULT_DATA = os.path.normpath(os.path.join(REPO, "..", "shared", "data", "gaitmap"))
DEFAULT_BINARIES = [os.path.join(REPO, "build", b, "daemon", "gaitd-offline")
                    for b in ("release", "dev", "ci")]
RATE_HZ = 204.8
FEET = ("left_sensor", "right_sensor")
AXES = ("gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z")


def parse_args(argv):
    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog='Arguments after "--" are passed on to gaitd-offline (estimator settings).')
    p.add_argument("--data-dir", default=DEFAULT_DATA,
                   help="folder with the gaitmap files (default: %(default)s)")
    p.add_argument("--imu", default="imu_sample.csv",
                   help="IMU recording, in --data-dir (default: %(default)s)")
    p.add_argument("--reference", default="derived_mocap_stride_length_per_stride.csv",
                   help="reference stride lengths, in --data-dir (default: %(default)s)")
    p.add_argument("--gaitd-offline", dest="binary", default=None,
                   help="the gaitd-offline binary (default: the first of "
                        + ", ".join(os.path.relpath(b, REPO) for b in DEFAULT_BINARIES)
                        + " that exists)")
    p.add_argument("--tolerance", type=float, default=0.25,
                   help="largest border distance for a match, s (default: %(default)s)")
    p.add_argument("--keep", metavar="DIR", default=None,
                   help="keep the per-foot CSV and stride JSON files in DIR")
    own, passthrough = argv, []
    if "--" in argv:
        i = argv.index("--")
        own, passthrough = argv[:i], argv[i + 1:]
    args = p.parse_args(own)
    args.passthrough = passthrough
    return args


def find_binary(path):
    if path:
        if not os.access(path, os.X_OK):
            sys.exit(f"gaitmap_compare.py: {path}: not an executable")
        return path
    for b in DEFAULT_BINARIES:
        if os.access(b, os.X_OK):
            return b
    sys.exit("gaitmap_compare.py: gaitd-offline not found (build it, or give --gaitd-offline)")


def read_imu(path):
    """{foot: (index column, {axis: column})} from the two-header-row CSV."""
    with open(path) as f:
        sensors = f.readline().strip().split(",")
        axes = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=2)
    if data.ndim != 2 or data.shape[1] != len(sensors):
        sys.exit(f"gaitmap_compare.py: {path}: expected {len(sensors)} columns")
    feet = {}
    for foot in FEET:
        cols = {}
        for axis in AXES:
            hits = [i for i, (s, a) in enumerate(zip(sensors, axes)) if s == foot and a == axis]
            if len(hits) != 1:
                sys.exit(f"gaitmap_compare.py: {path}: no single column {foot}/{axis}")
            cols[axis] = data[:, hits[0]]
        feet[foot] = (data[:, 0], cols)
    return feet


def write_offline_csv(path, index, cols):
    table = np.column_stack([index / RATE_HZ] + [cols[a] for a in AXES])
    header = ("time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n"
              f"# gaitmap imu_sample: time_s = sample index / {RATE_HZ} Hz; gyro deg/s, acc m/s^2")
    # Comment lines may follow the header (docs/offline-csv.md).
    np.savetxt(path, table, delimiter=",", fmt="%.17g", header=header, comments="")


def run_gaitd(binary, csv_path, strides_path, passthrough):
    cmd = [binary, "--input", csv_path, "--gyro-unit", "deg/s", "--accel-unit", "m/s2",
           "--rate", str(RATE_HZ), "--strides", strides_path] + passthrough
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"gaitmap_compare.py: gaitd-offline failed ({r.returncode}): {r.stderr.strip()}")
    with open(strides_path) as f:
        strides = [json.loads(line) for line in f if line.strip()]
    return strides, r.stderr.strip()


def read_reference(path):
    with open(path) as f:
        names = f.readline().strip().split(",")
        rows = [line.strip().split(",") for line in f if line.strip()]
    col = {n: i for i, n in enumerate(names)}
    ref = {foot: [] for foot in FEET}
    for r in rows:
        ref[r[col["sensor"]]].append({
            "s_id": int(r[col["s_id"]]),
            "start_s": float(r[col["start_imu_sample_204.8Hz"]]) / RATE_HZ,
            "end_s": float(r[col["end_imu_sample_204.8Hz"]]) / RATE_HZ,
            "length_m": float(r[col["stride_length_m_heel_marker"]]),
        })
    return ref


def distance(t, lo, hi):
    """Distance of t to the interval [lo, hi] (0 inside)."""
    return max(lo - t, 0.0, t - hi)


def stance_intervals(strides):
    """Per estimated stride: the start and end foot-flat intervals, s."""
    out = []
    for i, s in enumerate(strides):
        end_hi = s["t_end_s"]
        if i + 1 < len(strides) and abs(strides[i + 1]["t_start_s"] - s["t_end_s"]) < 1e-9:
            end_hi = strides[i + 1]["t_heel_off_s"]
        out.append(((s["t_start_s"], s["t_heel_off_s"]), (s["t_end_s"], end_hi)))
    return out


def match(refs, strides, tolerance):
    """{reference position: estimated position}, closest pairs first, one-to-one."""
    ivals = stance_intervals(strides)
    pairs = []
    for i, r in enumerate(refs):
        for j, ((a0, a1), (b0, b1)) in enumerate(ivals):
            d0 = distance(r["start_s"], a0, a1)
            d1 = distance(r["end_s"], b0, b1)
            if d0 <= tolerance and d1 <= tolerance:
                pairs.append((max(d0, d1), d0 + d1, i, j))
    pairs.sort()
    used_r, used_e, out = set(), set(), {}
    for _, _, i, j in pairs:
        if i not in used_r and j not in used_e:
            used_r.add(i)
            used_e.add(j)
            out[i] = j
    return out


def stats(errors):
    e = np.asarray(errors, dtype=float)
    if e.size == 0:
        return "n/a"
    sd = e.std(ddof=1) if e.size > 1 else 0.0
    return (f"mean {e.mean() * 100:+.1f} cm, SD {sd * 100:.1f} cm, "
            f"MAE {np.abs(e).mean() * 100:.1f} cm (n = {e.size})")


def compare_foot(foot, refs, strides, tolerance):
    m = match(refs, strides, tolerance)
    print(f"\n{foot}: {len(refs)} reference strides, {len(strides)} estimated")
    print(f"{'s_id':>4} {'ref start':>9} {'ref end':>8} {'est':>4} {'ref m':>7} {'est m':>7} "
          f"{'error m':>8} {'valid':>5}")
    errors, valid_errors = [], []
    for i, r in enumerate(refs):
        line = f"{r['s_id']:>4} {r['start_s']:>9.3f} {r['end_s']:>8.3f}"
        if i not in m:
            print(f"{line} {'-':>4} {r['length_m']:>7.3f} {'-':>7} {'-':>8} {'-':>5}  unmatched")
            continue
        s = strides[m[i]]
        err = s["length_m"] - r["length_m"]
        errors.append(err)
        if s["valid"]:
            valid_errors.append(err)
        note = "" if s["valid"] else "  " + s.get("reason", "")
        print(f"{line} {s['index']:>4} {r['length_m']:>7.3f} {s['length_m']:>7.3f} {err:>+8.3f} "
              f"{str(s['valid']).lower():>5}{note}")
    matched = len(m)
    extra = len(strides) - matched
    used = set(m.values())
    for j, s in enumerate(strides):
        if j not in used:
            print(f"   extra: est {s['index']:>3}  {s['t_start_s']:.3f}-{s['t_end_s']:.3f} s  "
                  f"{s['length_m']:.3f} m  valid {str(s['valid']).lower()} {s.get('reason', '')}")
    print(f"{foot}: matched {matched}, unmatched {len(refs) - matched}, extra {extra}")
    print(f"{foot}: error (estimated - reference): {stats(errors)}")
    if len(valid_errors) != len(errors):
        print(f"{foot}: valid strides only: {stats(valid_errors)}")
    return errors, valid_errors, matched, len(refs) - matched, extra


def main(argv):
    args = parse_args(argv)
    binary = find_binary(args.binary)
    imu_path = os.path.join(args.data_dir, args.imu)
    ref_path = os.path.join(args.data_dir, args.reference)
    for p in (imu_path, ref_path):
        if not os.path.exists(p):
            sys.exit(f"gaitmap_compare.py: {p}: not found (see --data-dir)")
    feet = read_imu(imu_path)
    ref = read_reference(ref_path)
    print(f"gaitd-offline: {binary}")
    print(f"data: {imu_path}")
    workdir = args.keep or tempfile.mkdtemp(prefix="gaitmap_compare_")
    os.makedirs(workdir, exist_ok=True)
    totals = [[], [], 0, 0, 0]
    try:
        for foot in FEET:
            csv_path = os.path.join(workdir, f"{foot}.csv")
            strides_path = os.path.join(workdir, f"{foot}_strides.jsonl")
            write_offline_csv(csv_path, *feet[foot])
            strides, summary = run_gaitd(binary, csv_path, strides_path, args.passthrough)
            print(summary)
            result = compare_foot(foot, ref[foot], strides, args.tolerance)
            for k in range(2):
                totals[k] += result[k]
            for k in range(2, 5):
                totals[k] += result[k]
    finally:
        if not args.keep:
            for name in os.listdir(workdir):
                os.remove(os.path.join(workdir, name))
            os.rmdir(workdir)
    print(f"\nboth feet: matched {totals[2]}, unmatched {totals[3]}, extra {totals[4]}")
    print(f"both feet: error (estimated - reference): {stats(totals[0])}")
    if len(totals[1]) != len(totals[0]):
        print(f"both feet: valid strides only: {stats(totals[1])}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
