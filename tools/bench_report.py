#!/usr/bin/env python3
"""Markdown tables of the medians in Google Benchmark JSON files (as tools/bench.sh writes them).

    tools/bench_report.py RUN_DIR                  one table per program: median wall time, spread, counters
    tools/bench_report.py RUN_DIR --base BASE_DIR  the same benchmarks in two runs and the ratio of their medians
    tools/bench_report.py RUN_DIR --filter REGEX   only the benchmarks whose name matches

Needs repetitions (the median and coefficient-of-variation aggregates); a file without them is reported.
"""
import argparse
import json
import pathlib
import re
import sys

SCALE = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}


def format_seconds(seconds):
    for unit, factor in (("s", 1.0), ("ms", 1e-3), ("us", 1e-6)):
        if seconds >= factor:
            return f"{seconds / factor:.3g} {unit}"
    return f"{seconds / 1e-9:.3g} ns"


def format_counter(value):
    if value != 0 and (abs(value) >= 1e5 or abs(value) < 1e-3):
        return f"{value:.3g}"
    return f"{value:.4g}"


def medians(path):
    """{run name: (median seconds, cv of the wall time or None, {counter: median})} in file order."""
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not a Google Benchmark JSON file ({e})") from None
    rows, cvs = {}, {}
    standard = {"name", "family_index", "per_family_instance_index", "run_name", "run_type", "repetitions",
                "repetition_index", "threads", "iterations", "real_time", "cpu_time", "time_unit",
                "aggregate_name", "aggregate_unit", "error_occurred", "error_message"}
    for b in data.get("benchmarks", []):
        if b.get("run_type") != "aggregate":
            continue
        name = b["run_name"]
        if b["aggregate_name"] == "median":
            counters = {k: v for k, v in b.items() if k not in standard and isinstance(v, (int, float))}
            rows[name] = (b["real_time"] * SCALE[b["time_unit"]], counters)
        elif b["aggregate_name"] == "cv":
            cvs[name] = b["real_time"]  # a fraction (aggregate_unit "percentage")
    return {name: (t, cvs.get(name), c) for name, (t, c) in rows.items()}


def table(program, run, base, pattern):
    names = [n for n in run if pattern.search(n)]
    if not names:
        return ""
    counter_names = []
    for n in names:
        for c in run[n][2]:
            if c not in counter_names:
                counter_names.append(c)
    head = ["benchmark", "median"] + (["base", "median / base"] if base is not None else ["cv"]) + counter_names
    lines = [f"### {program}", "", "| " + " | ".join(head) + " |",
             "| --- |" + " ---: |" * (len(head) - 1)]
    for n in names:
        t, cv, counters = run[n]
        cells = [f"`{n}`", format_seconds(t)]
        if base is not None:
            if n in base:
                cells += [format_seconds(base[n][0]), f"{t / base[n][0]:.3f}"]
            else:
                cells += ["", ""]
        else:
            cells.append("" if cv is None else f"{100 * cv:.1f}%")
        cells += [format_counter(counters[c]) if c in counters else "" for c in counter_names]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run", type=pathlib.Path)
    parser.add_argument("--base", type=pathlib.Path)
    parser.add_argument("--filter", default="")
    args = parser.parse_args()
    files = sorted(args.run.glob("*.json"))
    if not files:
        sys.exit(f"bench_report.py: no *.json in {args.run}")
    pattern = re.compile(args.filter)
    status = 0
    for path in files:
        try:
            run = medians(path)
            base = None
            if args.base is not None:
                other = args.base / path.name
                base = medians(other) if other.exists() else {}
        except (ValueError, KeyError) as e:
            print(f"bench_report.py: {e}", file=sys.stderr)
            status = 1
            continue
        if not run:
            print(f"bench_report.py: {path}: no median aggregates (run with --benchmark_repetitions >= 2)",
                  file=sys.stderr)
            status = 1
            continue
        text = table(path.stem, run, base, pattern)
        if text:
            print(text)
    sys.exit(status)


if __name__ == "__main__":
    main()
