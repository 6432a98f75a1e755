"""bmm.fuse against the command it wraps: for the same arguments its MAPs are the bits of `bmm fuse`'s
w,x,y,z (printed with 17 significant digits, so float() of the text is the double), its error_deg and
log_density those of the command's CSV and JSON lines; an array gives what its CSV file gives; the
thread count changes nothing; bad arguments raise with the command's message. The sequences come
from `bmm synth` (seeded); the command is $BMM_CLI (set by CTest) or the build's tools/bmm.
"""
import json
import os
import pathlib
import subprocess
import warnings

import numpy as np
import pytest

import bmm


def find_cli():
    path = os.environ.get("BMM_CLI")
    if path:
        return path
    guess = pathlib.Path(bmm.__file__).resolve().parents[2] / "tools" / "bmm"
    return str(guess) if guess.exists() else None


CLI = find_cli()
pytestmark = pytest.mark.skipif(CLI is None, reason="the bmm command is not built (set BMM_CLI)")


def run_cli(*args):
    return subprocess.run([CLI, *args], capture_output=True, text=True)


def cli_fuse(*args):
    """The command's CSV lines as (views, maps, error_deg or None)."""
    r = run_cli("fuse", *args)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    rows = [line.split(",") for line in lines[1:]]
    views = np.array([int(row[0]) for row in rows], dtype=np.uint64)
    maps = np.array([[float(v) for v in row[1:5]] for row in rows])
    errors = np.array([float(row[5]) for row in rows]) if lines[0].endswith("error_deg") else None
    return views, maps, errors


def cli_error(*args):
    r = run_cli("fuse", *args)
    assert r.returncode == 2
    prefix = "bmm fuse: error: "
    assert r.stderr.startswith(prefix), r.stderr
    return r.stderr[len(prefix):].strip()


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    root = tmp_path_factory.mktemp("fuse")
    for obj, extra in [("valve", []), ("filter", ["--views", "12"]), ("bunny", ["--sequences", "1"]),
                       ("control", ["--motion", "spin"]), ("mug", ["--sequences", "1", "--motion", "tumble"])]:
        r = run_cli("synth", obj, "--out-dir", str(root / obj), "--seed", "7", *(extra or ["--views", "10"]))
        assert r.returncode == 0, r.stderr
    return root


# (sequence file, bmm.fuse keyword arguments); flags are the keywords with '_' -> '-'.
CASES = [
    ("valve/sequence.csv", dict(model="gaussian", particles=20000)),
    ("valve/sequence.csv", dict(model="gaussian", filter="mr", nmax=5, kappa=-80.5, alpha=[0.9, 0.1])),
    ("valve/sequence.csv", dict(model="gaussian", filter="histogram", grid=20000)),
    ("valve/sequence.csv", dict(filter="raw")),
    ("valve/sequence.csv", dict(filter="average")),
    ("filter/sequence.csv", dict(model="symmetric", particles=20000, seed=11, folds=4, symmetry_axis=(0, 0, 1))),
    ("filter/sequence.csv", dict(model="symmetric", filter="mr", symmetry_group="D2", symmetry_second_axis="1,0,0")),
    ("bunny/seq_00.csv", dict(model="views", directions="bunny/directions.csv", particles=20000, view_kappa=-300)),
    ("bunny/seq_00.csv", dict(model="views", directions="bunny/directions.csv", filter="mr", nmax=8)),
    ("control/sequence.csv", dict(model="gaussian", particles=20000, process_kappa=-2000, truth_file="control/truth.csv")),
    ("mug/seq_00.csv", dict(model="views", directions="mug/directions.csv", filter="mr", process_kappa=-1000,
                            truth_file="mug/seq_00_truth.csv")),
    ("valve/sequence.csv", dict(model="gaussian", filter="mr", truth=[1, 0, 0, 0])),
]


def flags(data, options):
    out = []
    for name, value in options.items():
        if isinstance(value, (list, tuple)):
            value = ",".join(str(v) for v in value)
        elif isinstance(value, str) and value.endswith(".csv"):
            value = str(data / value)
        out += ["--" + name.replace("_", "-"), str(value)]
    return out


def with_paths(data, options):
    return {k: (str(data / v) if isinstance(v, str) and v.endswith(".csv") else v) for k, v in options.items()}


@pytest.mark.parametrize("sequence,options", CASES)
def test_fuse_equals_the_command_bit_for_bit(data, sequence, options):
    views, maps, errors = cli_fuse(str(data / sequence), *flags(data, options))
    result = bmm.fuse(str(data / sequence), full=True, **with_paths(data, options))
    assert result.maps.shape == (len(views), 4) and result.maps.dtype == np.float64
    np.testing.assert_array_equal(result.views, views)
    np.testing.assert_array_equal(result.maps, maps)  # exact: the same doubles
    if errors is None:
        assert result.error_deg is None
    else:
        np.testing.assert_array_equal(result.error_deg, errors)
    np.testing.assert_array_equal(bmm.fuse(str(data / sequence), **with_paths(data, options)), maps)


def test_log_density_and_summary_equal_the_json_lines(data):
    options = dict(model="gaussian", particles=20000, seed=3)
    r = run_cli("fuse", str(data / "valve/sequence.csv"), "--json", *flags(data, options))
    assert r.returncode == 0, r.stderr
    lines = [json.loads(line) for line in r.stdout.splitlines()]
    result = bmm.fuse(str(data / "valve/sequence.csv"), full=True, **options)
    np.testing.assert_array_equal(result.log_density, [line["log_density"] for line in lines])
    for mine, theirs in zip(result.summaries, (line["summary"] for line in lines)):
        timeless = [k for k in theirs if not k.endswith("seconds")]
        assert {k: mine[k] for k in timeless} == {k: theirs[k] for k in timeless}
    # The baselines have no posterior density.
    assert np.all(np.isnan(bmm.fuse(str(data / "valve/sequence.csv"), filter="raw", full=True).log_density))


def test_an_array_gives_what_its_file_gives(data):
    for sequence, options in [("valve/sequence.csv", dict(model="gaussian", particles=20000)),
                              ("bunny/seq_00.csv", dict(model="views", directions="bunny/directions.csv", filter="mr")),
                              ("control/sequence.csv", dict(model="gaussian", filter="mr", process_kappa=-2000))]:
        path = data / sequence
        table = np.loadtxt(path, delimiter=",", skiprows=1)
        expected = bmm.fuse(str(path), **with_paths(data, options))
        np.testing.assert_array_equal(bmm.fuse(table, **with_paths(data, options)), expected)
        np.testing.assert_array_equal(bmm.fuse(np.asfortranarray(table), **with_paths(data, options)), expected)
    # A moving view sequence: its column names given.
    path = data / "mug/seq_00.csv"
    header = path.read_text().splitlines()[0].split(",")
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    options = dict(model="views", directions=str(data / "mug/directions.csv"), filter="mr", process_kappa=-1000)
    np.testing.assert_array_equal(bmm.fuse(table, columns=header, **options), bmm.fuse(str(path), **options))


def test_the_thread_count_changes_nothing(data):
    path = str(data / "bunny/seq_00.csv")
    options = dict(model="views", directions=str(data / "bunny/directions.csv"), particles=30000, seed=5)
    one = bmm.fuse(path, threads=1, **options)
    np.testing.assert_array_equal(bmm.fuse(path, threads=2, **options), one)
    np.testing.assert_array_equal(bmm.fuse(path, threads=0, **options), one)
    assert not np.array_equal(bmm.fuse(path, threads=1, **dict(options, seed=6)), one)  # the seed does matter


def test_bad_arguments_raise_the_commands_message(data):
    path = str(data / "valve/sequence.csv")
    for options in [dict(model="gaussian", kappa=5), dict(model="gaussian", folds=4), dict(model="gaussian", nmax=3),
                    dict(model="gaussian", alpha=[0.5, 0.2]), dict(model="views"), dict(), dict(model="cylinder"),
                    dict(model="gaussian", particles=-1), dict(model="symmetric", symmetry_group="Q7")]:
        expected = cli_error(path, *flags(data, options))
        with pytest.raises(bmm.FuseError) as e:
            bmm.fuse(path, **options)
        assert str(e.value) == expected
        assert isinstance(e.value, ValueError) and e.value.maps.shape == (0, 4) and len(e.value.views) == 0
    missing = str(data / "no-such-file.csv")
    with pytest.raises(bmm.FuseError) as e:
        bmm.fuse(missing, model="gaussian")
    assert str(e.value) == cli_error(missing, "--model", "gaussian")
    with pytest.raises(TypeError, match="no --bogus-flag"):
        bmm.fuse(path, model="gaussian", bogus_flag=1)
    with pytest.raises(TypeError, match="bool"):
        bmm.fuse(path, model="gaussian", particles=True)


def test_bad_arrays_raise_naming_the_problem(data):
    table = np.loadtxt(data / "valve/sequence.csv", delimiter=",", skiprows=1)
    bad = table.copy()
    bad[3, 2] = np.nan
    with pytest.raises(bmm.FuseError, match=":5"):  # the CSV's line 5: view 3
        bmm.fuse(bad, model="gaussian")
    bad = table.copy()
    bad[2, 0] = 1.5
    with pytest.raises(bmm.FuseError, match="row 2: view 1.5 is not a non-negative integer"):
        bmm.fuse(bad, model="gaussian")
    with pytest.raises(bmm.FuseError, match='header: missing column "z"'):
        bmm.fuse(table[:, :4], model="gaussian", columns=["view", "w", "x", "y"])
    with pytest.raises(bmm.FuseError, match=r"expected \(V, 5\)"):
        bmm.fuse(table[0], model="gaussian")
    with pytest.raises(bmm.FuseError, match=r"shape \(10, 5\); expected \(V, 4\) for the columns view,w,x,y"):
        bmm.fuse(table, model="gaussian", columns=["view", "w", "x", "y"])


def test_a_renormalized_alpha_is_a_warning(data):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        maps = bmm.fuse(str(data / "valve/sequence.csv"), model="gaussian", filter="mr", alpha=[0.96, 0.05])
    assert maps.shape == (10, 4)
    assert any("--alpha sums to 1.01, not 1: divided by the sum" in str(w.message) for w in caught)
