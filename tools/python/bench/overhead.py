#!/usr/bin/env python3
"""The Python package's overhead: the same calls timed through `bmm` and in C++ (the Google
Benchmark program bench_python_overhead), in one run, as the ratio Python / C++.

    PYTHONPATH=build/release/python python3 tools/python/bench/overhead.py build/release/bench/bench_python_overhead

Each Python call is timed like Google Benchmark times the C++ one: repeated for at least MIN_SECONDS,
the mean per call; both sides take the median of REPETITIONS such runs. The Python side pays for
what a user pays: the (N, 4) rows converted to the library's structure-of-arrays form and checked
(unit norm), the result copied into a new array, the measurement mixture built from Python values.
"""
import json
import math
import statistics
import subprocess
import sys
import time

import numpy as np

import bmm

REPETITIONS = 5
MIN_SECONDS = 0.5
ROWS = 100000


def per_call(fn):
    """Mean seconds per call over at least MIN_SECONDS (after one warm-up call)."""
    fn()
    calls, start = 0, time.perf_counter()
    while True:
        fn()
        calls += 1
        elapsed = time.perf_counter() - start
        if elapsed >= MIN_SECONDS:
            return elapsed / calls


def python_cases():
    b = bmm.Bingham([-40, -12, -3], np.eye(4))
    q = b.sample(ROWS, seed=1)
    seed = iter(range(10**9))

    golden = math.pi * (3 - math.sqrt(5))
    z = 1 - (np.arange(28) + 0.5) / 28
    r = np.sqrt(1 - z * z)
    directions = np.stack([r * np.cos(golden * np.arange(28)), r * np.sin(golden * np.arange(28)), z], axis=1)
    model = bmm.ViewClassificationModel(directions)
    smc = bmm.SmcFilter(particles=ROWS)
    k = [0]

    def smc_step():
        p = np.full(28, 0.3 / 27)
        p[k[0]] = 0.7
        a = 0.3 * k[0]
        camera = np.array([math.cos(a), math.sin(a) * 0.6, math.sin(a) * 0.8, 0.0])
        smc.step(model.measurement_mixture(camera / np.linalg.norm(camera), p))
        k[0] = (k[0] + 1) % 28

    return {
        "BM_python_baseline_log_density": ("Bingham.log_density, 100k rows (float64)", lambda: b.log_density(q)),
        "BM_python_baseline_log_density_parallel": ("  the same against C++ on both cores", lambda: b.log_density(q)),
        "BM_python_baseline_sample": ("Bingham.sample, 100k (exact)", lambda: b.sample(ROWS, seed=next(seed))),
        "BM_python_baseline_smc_step": ("SmcFilter.step, 100k particles, 28-view model", smc_step),
    }


def cxx_medians(program):
    out = subprocess.run([program, "--benchmark_filter=BM_python_baseline", "--benchmark_format=json",
                          f"--benchmark_repetitions={REPETITIONS}", f"--benchmark_min_time={MIN_SECONDS}",
                          "--benchmark_report_aggregates_only=true"], capture_output=True, text=True, check=True)
    medians = {}
    scale = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}
    for row in json.loads(out.stdout)["benchmarks"]:
        if row.get("aggregate_name") == "median":
            medians[row["run_name"].split("/")[0]] = row["real_time"] * scale[row["time_unit"]]
    return medians


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: overhead.py path/to/bench_python_overhead")
    cxx = cxx_medians(sys.argv[1])
    cases = python_cases()
    print(f"{'call':50} {'C++ ms':>9} {'Python ms':>10} {'overhead':>9}")
    for name, (label, fn) in cases.items():
        py = statistics.median(per_call(fn) for _ in range(REPETITIONS))
        c = cxx[name]
        print(f"{label:50} {1e3 * c:9.3f} {1e3 * py:10.3f} {100 * (py / c - 1):8.1f}%")


if __name__ == "__main__":
    main()
