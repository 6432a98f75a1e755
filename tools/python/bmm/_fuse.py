"""bmm.fuse: the command `bmm fuse` from Python, the same run loop and so the same bits."""
import json
import os
import warnings
from collections import namedtuple

import numpy as np

from . import _core

FuseResult = namedtuple("FuseResult", "views maps log_density error_deg summaries")
FuseResult.__doc__ = """The whole output of bmm.fuse(..., full=True), one entry per view fused:
views (V,) uint64; maps (V, 4) the MAP estimates (w, x, y, z); log_density (V,) the log posterior
density at each MAP (NaN for the raw and average baselines); error_deg (V,) the angle to the true
orientation in degrees, or None without truth / truth_file; summaries, the step summaries as dicts
(the JSON lines' "summary")."""


class FuseError(ValueError):
    """bmm.fuse failed: the message is the command's. `views` and `maps` hold the views fused before
    the failure (empty when the setup or the input was refused)."""

    def __init__(self, message, views, maps):
        super().__init__(message)
        self.views = views
        self.maps = maps


def _flag_value(name, value):
    # The text `bmm fuse --name VALUE` would get: numbers in their shortest round-trip form (the
    # command parses them back to the same doubles), lists comma-separated.
    if isinstance(value, (bool, np.bool_)):
        raise TypeError(f"fuse(): {name}={value!r}: expected a number, a string or a list, not a bool")
    if isinstance(value, (str, os.PathLike)):
        return os.fspath(value)
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, (list, tuple, np.ndarray)):
        items = np.asarray(value).ravel().tolist() if isinstance(value, np.ndarray) else list(value)
        return ",".join(_flag_value(name, v) for v in items)
    raise TypeError(f"fuse(): {name}={value!r}: expected a number, a string or a list")


def _header(model, columns, width):
    if columns is not None:
        return ",".join(str(c) for c in columns)
    if model == "views":
        return ",".join(["view", "cam_w", "cam_x", "cam_y", "cam_z"] + [f"p_{i}" for i in range(max(width - 5, 0))])
    names = ["view", "w", "x", "y", "z"]
    if width == 9:
        names += ["u_w", "u_x", "u_y", "u_z"]
    return ",".join(names)


def fuse(sequence, filter="smc", model=None, *, full=False, columns=None, **options):
    """Runs `bmm fuse` on `sequence` and returns the per-view MAP estimates as a (V, 4) array equal,
    to the last bit, to the w,x,y,z lines of the command with the same arguments.

    sequence: a CSV path (the command's SEQUENCE.csv) or a (V, C) array in the same columns: view,
    w, x, y, z (gaussian, symmetric, raw, average; 9 columns add u_w, u_x, u_y, u_z) or view, cam_w,
    cam_x, cam_y, cam_z, p_0, ..., p_{D-1} (views); `columns` names the columns of an array when
    these defaults do not fit (e.g. a moving view sequence).
    filter, model and **options: the command's flags with '-' -> '_' (kappa, alpha, particles, nmax,
    grid, seed, threads, directions, view_kappa, symmetry_axis, folds, symmetry_group,
    symmetry_second_axis, symmetry_rotations, symmetry, truth, truth_file, process_kappa); numbers,
    strings or lists (joined by commas); None = not given.
    full: return a FuseResult (views, maps, log_density, error_deg, summaries) instead.

    Raises FuseError (a ValueError) with the command's message; the views fused before a failure
    are in its `views` and `maps`. The run releases the GIL.
    """
    given = [("filter", filter), ("model", model)] + sorted(options.items())
    args = [(k, _flag_value(k, v)) for k, v in given if v is not None]
    if isinstance(sequence, (str, os.PathLike)):
        path, array, header, width = os.fspath(sequence), None, "", 0
    else:
        array = np.asarray(sequence)
        path = "sequence (array)"
        header = _header(model, columns, array.shape[1] if array.ndim == 2 else 5)
        width = header.count(",") + 1  # the C++ side checks the array's shape against it
    notes, views, maps, log_density, error_deg, summaries, error = _core._fuse(path, args, array, header, width)
    for note in notes:
        warnings.warn(f"bmm.fuse: {note}", stacklevel=2)
    if error is not None:
        raise FuseError(error, views, maps)
    if not full:
        return maps
    return FuseResult(views, maps, log_density, error_deg, [json.loads(s) for s in summaries])
