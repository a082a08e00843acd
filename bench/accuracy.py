#!/usr/bin/env python3
"""`make accuracy`: docs/accuracy.md's accuracy and speed tables from the tests' and benches' output.

Reads the output of `cargo test --release -- --nocapture` (lines
`FIGURE<TAB>table<TAB>what<TAB>setting<TAB>measured<TAB>test`, printed by the tests'
`common::figure` as they measure) and the benchmark reports (`bench-*.md` written by
`omnitrack bench`) and writes docs/accuracy.md. Nothing is typed by hand: a figure that
no test printed is not in the tables.

With --demo DIR (the output folder of `omnitrack demo`) and --uncertainty JSON (the
`omnitrack uncertainty --json` of the demo's stand), a section with the demo's own
figures: its log against the truth, its Table 4 as measured, and the stand's uncertainty.

Usage: accuracy.py --tests LOG [--bench REPORT.md ...] [--demo DIR --uncertainty JSON]
                   --out docs/accuracy.md
"""
import argparse
import datetime
import json
import os
import re
import sys

INTRO = """Every figure below was measured by a test or a benchmark: `make accuracy` runs every
test with its figures (`cargo test --release -- --nocapture`), then `make bench-calib`,
`make bench-track` and `make bench-console`, then `omnitrack demo` and `omnitrack
uncertainty` on the demo's stand (docs/uncertainty_map.png), and writes this file. Each test asserts its
own figure as a regression guard at about twice today's value, so a real loss of accuracy
fails `make test`.

How to read them: the "accuracy" rows with the true camera and a flat plate at exactly
`marker_height_m` (the estimator's own assumptions) are the **image-processing floor**.
The "error sources" rows (one 4K run of 20 frames) are the **stand's accuracy** under its
real error sources, one at a time, each agreeing frame by frame with the error the
geometry predicts; the whole pipeline with its own calibration and floor frame (test
`pipeline`, and `make demo`) is the honest end-to-end figure. Benchmarks compare against
baselines measured in the same run (the Python baselines are `bench/calib_baseline.py`
and `bench/track_baseline.py`, run with opencv-contrib-python from PyPI in `.venv-bench`;
the caliscope references come from `bench/caliscope_reference.py`).
"""


def fail(msg):
    print(f"accuracy.py: {msg}", file=sys.stderr)
    sys.exit(2)


def read_figures(path):
    tables = {}
    with open(path, encoding="utf-8", errors="replace") as f:
        for n, line in enumerate(f, 1):
            if not line.startswith("FIGURE\t"):
                continue
            parts = line.rstrip("\n").split("\t")
            if len(parts) != 6:
                fail(f"{path}:{n}: a FIGURE line needs 6 tab-separated fields, got {len(parts)}")
            _, table, what, setting, measured, test = parts
            tables.setdefault(table, []).append((what, setting, measured, test))
    if not tables:
        fail(f"{path}: no FIGURE lines (run the tests with --nocapture)")
    return tables


def render(tables, benches):
    out = []
    order = ["accuracy", "UVC camera", "rolling shutter", "error sources", "corner accuracy", "calibration", "real video", "simulator"]
    rank = lambda t: (order.index(t) if t in order else len(order), t)
    for table, rows in sorted(tables.items(), key=lambda kv: rank(kv[0])):
        # Tests run in parallel: order rows by test (stable within a test) so the tables
        # do not change with the scheduling.
        rows = sorted(rows, key=lambda r: r[3])
        out.append(f"### {table[0].upper() + table[1:]}\n")
        out.append("| what | setting | measured | test |")
        out.append("|---|---|---|---|")
        for what, setting, measured, test in rows:
            out.append(f"| {what} | {setting} | {measured} | `{test}` |")
        out.append("")
    for path in benches:
        with open(path, encoding="utf-8") as f:
            text = f.read().strip()
        out.append(f"### Speed: `{os.path.basename(path)}`\n")
        lines = text.splitlines()
        # The report's first line is its caption; the rest is the table and its ratios.
        out.append(lines[0] + "\n")
        out.extend(lines[1:])
        out.append("")
    return "\n".join(out)


def demo_section(demo, uncertainty):
    """The demo's log lines (without their timings), its measured Table 4 and the stand's
    uncertainty at the centre and at its worst, as the demo and `uncertainty` wrote them."""
    summary_path = os.path.join(demo, "results", "summary.md")
    try:
        with open(summary_path, encoding="utf-8") as f:
            summary = f.read()
        with open(uncertainty, encoding="utf-8") as f:
            u = json.load(f)
    except (OSError, ValueError) as e:
        fail(f"{e}")
    log = re.search(r"```text\n(.*?)```", summary, re.S)
    table = re.search(r"## Table 4, measured by the vision pipeline\n\n(.*?)\n\n", summary, re.S)
    if not log or not table:
        fail(f"{summary_path}: no log or no measured Table 4 (not a demo summary)")
    out = ["### The demo (`make demo`)\n"]
    out.append("Its log against the truth (`out/demo/results/summary.md`):\n")
    out.append("```text")
    out.extend(re.sub(r"^\[\s*[0-9.]+ s\] ", "", l) for l in log.group(1).strip().splitlines())
    out.append("```\n")
    out.append("Its Table 4, measured by the vision pipeline (5 runs per group, trimmed to 3):\n")
    out.append(table.group(1).strip() + "\n")
    c = u["centre"]
    out.append(
        "The demo stand's uncertainty (`omnitrack uncertainty` on its camera.yaml and "
        f"ground.yaml, {u['grid'][0]} x {u['grid'][1]} grid, map in "
        "[uncertainty_map.png](uncertainty_map.png)): at the centre "
        f"({c['x_m']:.2f}, {c['y_m']:.2f}) m a position is known to "
        f"{c['sigma_xy_mm']:.2f} mm and the heading to {c['sigma_phi_deg']:.4f} deg; the "
        f"largest over the field are {u['max_sigma_xy_mm']:.2f} mm and "
        f"{u['max_sigma_phi_deg']:.4f} deg; {u['unseen_points']} grid points where the "
        "camera does not see the whole marker.\n"
    )
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tests", required=True)
    ap.add_argument("--bench", nargs="*", default=[])
    ap.add_argument("--demo")
    ap.add_argument("--uncertainty")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    if (a.demo is None) != (a.uncertainty is None):
        fail("--demo and --uncertainty go together")
    body = render(read_figures(a.tests), a.bench)
    if a.demo:
        body = demo_section(a.demo, a.uncertainty) + "\n" + body
    stamp = datetime.date.today().isoformat()
    doc = (
        "# Accuracy and speed\n\n"
        f"Generated by `make accuracy` on {stamp} from the tests' and benchmarks' own output "
        "(do not edit by hand). Each row names the test that measured it.\n\n"
        + INTRO + "\n" + body
    )
    tmp = a.out + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(doc)
    os.replace(tmp, a.out)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
