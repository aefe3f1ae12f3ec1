#!/usr/bin/env python3
"""Pre-peak figures of a two-platen crush from its run directory (stdlib only).

Usage: tools/crush_symmetry.py RUN_DIR [--from FRACTION] [--smooth SECONDS]

Reads RUN_DIR/history.csv (and summary.json when present) and prints:
  * F_max [N] and the travel at the peak (the history row of largest mean force; summary.json's
    per-step F_max is printed beside it when present);
  * the largest relative platen difference | |F_top| - |F_bot| | / F (F the mean of the two)
    over the rows with F >= FRACTION F_max (default 0.1) up to the peak, with where it occurs;
  * the same for the forces averaged over a moving window of SMOOTH seconds (default 0:
    off; rows after the peak are left out, so the window is one-sided there), which removes
    the rattling of the grain between the platens if SMOOTH spans whole periods of it;
  * the dominant period of F_top + F_bot (the net axial force, m a_z of the grain) from the
    spacing of its sign changes in the window: an oscillating sign means ringing, a
    persistent sign a genuine asymmetry;
  * max |balance_error| / E_W over all rows (E_W > 1e-9 J), max E_K / E_int before the
    peak after the tools' ramp (--ramp, default 2e-6 s), and the energy shares at the peak.
"""

import argparse
import csv
import json
import os
import sys


def load(run_dir):
    with open(os.path.join(run_dir, "history.csv"), newline="") as f:
        rows = list(csv.reader(f))
    head = rows[0]
    data = [[float(x) for x in r] for r in rows[1:] if r]
    col = {}
    for i, h in enumerate(head):
        col[h.split(" [")[0]] = i
    return col, data


def moving_average(t, y, width):
    """Mean of y over [t_i - width/2, t_i + width/2] (trapezoids), for each row."""
    if width <= 0.0:
        return list(y)
    out = []
    n = len(t)
    lo = 0
    hi = 0
    for i in range(n):
        while lo < i and t[lo] < t[i] - 0.5 * width:
            lo += 1
        while hi + 1 < n and t[hi + 1] <= t[i] + 0.5 * width:
            hi += 1
        if hi == lo:
            out.append(y[i])
            continue
        s = 0.0
        for k in range(lo, hi):
            s += 0.5 * (y[k] + y[k + 1]) * (t[k + 1] - t[k])
        out.append(s / (t[hi] - t[lo]))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run_dir")
    ap.add_argument("--from", dest="frac", type=float, default=0.1)
    ap.add_argument("--smooth", type=float, default=0.0)
    ap.add_argument("--ramp", type=float, default=2e-6)
    a = ap.parse_args()
    col, d = load(a.run_dir)
    t = [r[col["time"]] for r in d]
    f = [r[col["force"]] for r in d]
    top = [r[col["top_force_axial"]] for r in d]
    bot = [r[col["bottom_force_axial"]] for r in d]
    peak = max(range(len(d)), key=lambda i: f[i])
    f_max = f[peak]
    summ = {}
    p = os.path.join(a.run_dir, "summary.json")
    if os.path.exists(p):
        with open(p) as fh:
            summ = json.load(fh)
    print(f"rows {len(d)}, row interval {t[1] - t[0]:.3e} s, steps {int(d[-1][0])}")
    print(
        f"F_max (rows) {f_max:.4f} N at travel {d[peak][col['travel']]:.4e} m;"
        f" summary f_max {summ.get('f_max', float('nan')):.4f} N"
    )
    start = next(i for i in range(peak + 1) if f[i] >= a.frac * f_max)

    def worst(tp, bt, ff):
        w, at = 0.0, start
        for i in range(start, peak + 1):
            r = abs(abs(tp[i]) - abs(bt[i])) / ff[i]
            if r > w:
                w, at = r, i
        return w, at

    w, at = worst(top, bot, f)
    print(
        f"window rows {start}..{peak} (F >= {a.frac} F_max from travel"
        f" {d[start][col['travel']]:.3e} m)"
    )
    print(
        f"max platen asymmetry {w:.4f} at travel {d[at][col['travel']]:.3e} m"
        f" (F {f[at]:.3f} N, top {top[at]:.3f}, bottom {bot[at]:.3f});"
        f" at the peak {abs(abs(top[peak]) - abs(bot[peak])) / f_max:.4f}"
    )
    if a.smooth > 0.0:
        # Only rows up to the peak: the window must not reach into the load drop.
        tp = t[: peak + 1]
        ts = moving_average(tp, top[: peak + 1], a.smooth)
        bs = moving_average(tp, bot[: peak + 1], a.smooth)
        fs = moving_average(tp, f[: peak + 1], a.smooth)
        ws, ats = worst(ts, bs, fs)
        print(
            f"smoothed over {a.smooth:.2e} s: max asymmetry {ws:.4f} at travel"
            f" {d[ats][col['travel']]:.3e} m"
        )
    net = [top[i] + bot[i] for i in range(len(d))]
    crossings = [
        t[i] for i in range(start + 1, peak + 1) if (net[i] > 0.0) != (net[i - 1] > 0.0)
    ]
    pos = sum(1 for i in range(start, peak + 1) if net[i] > 0.0)
    n = peak + 1 - start
    if len(crossings) >= 2:
        period = 2.0 * (crossings[-1] - crossings[0]) / (len(crossings) - 1)
        print(
            f"net force F_top + F_bot: {len(crossings)} sign changes in the window,"
            f" mean period {period:.3e} s; positive in {pos}/{n} rows"
        )
    else:
        print(f"net force: {len(crossings)} sign changes; positive in {pos}/{n} rows")
    wb = 0.0
    for r in d:
        if r[col["E_W"]] > 1e-9:
            wb = max(wb, abs(r[col["balance_error"]]) / r[col["E_W"]])
    qs = max(
        (d[i][col["quasi_static_ratio"]] for i in range(peak + 1) if t[i] >= a.ramp),
        default=0.0,
    )
    print(f"max |balance|/E_W {wb:.4f}; max E_K/E_int before the peak {qs:.4f}")
    r = d[peak]
    ew = r[col["E_W"]]
    if ew > 0.0:
        names = ["E_K", "E_S", "E_E", "E_D", "E_F", "E_contact", "E_V"]
        shares = ", ".join(f"{k} {r[col[k]] / ew:.3f}" for k in names if k in col)
        print(f"energy shares of E_W {ew:.4e} J at the peak: {shares}")
    if "time_step" in summ:
        print(f"time step used {summ['time_step']['used']:.4e} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
