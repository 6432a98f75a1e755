#!/usr/bin/python3
"""Regenerates every figure in docs/figures/ from scratch with a built bmm (it builds nothing):

    python3 tools/figures.py path/to/bmm [OUT_DIR]      (OUT_DIR defaults to docs/figures)

The data come from the command (`bmm synth`), the numbers from the Python package `bmm` (samples,
Runnalls' reduction, `bmm.fuse`: the command's run loop, so the command's bits), the pictures from
matplotlib (Agg, PNG). The package is imported as it is if it is importable, otherwise from the build
the command belongs to (<build>/python beside <build>/tools/bmm).

Fig. 1: EGIs of B(K, V) with mode at the identity, v3 = (0,0,0,1), k1 = k2 = -900 and k3 in {-900, -480,
        0} (paper sec. II), n = 100000 rotations of p = (1,1,1)/sqrt 3: the equal-area map
        (fig1_*.png) and the sphere (fig1_*_sphere.png).
Fig. 2: an 8-component mixture, two components per fold of a 4-fold symmetry about z, reduced one
        component at a time with Runnalls' merge (paper eq. 14; N = 8..1), drawn as Fig. 1.
Fig. 3: MAP error over the views of `bmm synth valve|filter --seed 1` for the best SMC and M+R settings
        of Table II, beside the baselines (filter raw|average|histogram): the raw measurement, the
        quaternion average and the histogram filter on a 300,000-rotation grid.
Fig. 4: MAP error over the views of the 20 synthetic bunny and mug sequences (SMC, view model, view
        kappa -27 for the bunny and -120 for the mug, as in the paper); fig4_*_baselines.png: the
        per-view mean and median over the 20 sequences of SMC and of the histogram filter with the
        same view model (raw and average need rotation measurements: none here).
Tracking: MAP error over the views of a tumbling valve (synth valve --seed 1 --motion tumble, 5-15
        deg a view, process noise KP = -2000, heavy noise with 10% outlier views, 40 views), SMC and
        M+R (p_G, kappa -400, alpha (.9, .1)) with the prediction against the same filters on the
        file without the motion columns (static) and the raw measurement.

Beside each PNG goes a JSON summary (the fields of `bmm egi` / `bmm plot-errors`, numbers with 17
significant digits), and for Fig. 3 and the tracking figure the fused CSVs (as `bmm fuse` writes them).
Every EGI is also computed by `bmm egi` and compared with ours (peak bin, count, density, merge
costs); a difference is reported and makes the exit status 1. FIG4_PARTICLES=10000 for a quick run
(the SMC particles of Fig. 4; the paper's 100000 by default). Everything is seeded: the same bmm
and matplotlib give the same files.
"""
import json
import math
import os
import pathlib
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib import cm, colors  # noqa: E402
from matplotlib.ticker import LogFormatter, MaxNLocator  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

bmm = None  # the Python package, imported by import_bmm()

SAMPLES = 100000  # n of the EGIs (the paper's)
SEED = 1
POINT = (1.0, 1.0, 1.0)  # the base point p of the EGIs, normalized
BINS = (360, 180)  # EGI grid: longitude columns, bands of equal z
DPI = 100
CHECK_FAILURES = []  # differences between our EGI summaries and `bmm egi`'s


# --- Output in the command's formats ------------------------------------------------------------

def format_number(v):
    """A JSON scalar as the command writes it (io::format_json): floats with 17 significant digits."""
    if isinstance(v, bool) or v is None:
        return json.dumps(v)
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        if not math.isfinite(v):
            return "null"
        text = "%.17g" % float(v)
        return text if any(c in text for c in ".eE") else text + ".0"
    return json.dumps(v, ensure_ascii=False)


def format_json(value, indent=0):
    """JSON text laid out as io::format_json: two-space indent, arrays of scalars on one line."""
    inner = " " * (indent + 2)
    if isinstance(value, dict) and value:
        items = [inner + json.dumps(k) + ": " + format_json(v, indent + 2) for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + " " * indent + "}"
    if isinstance(value, (list, tuple)) and value:
        if all(not isinstance(v, (dict, list, tuple)) for v in value):
            return "[" + ", ".join(format_number(v) for v in value) + "]"
        items = [inner + format_json(v, indent + 2) for v in value]
        return "[\n" + ",\n".join(items) + "\n" + " " * indent + "]"
    if isinstance(value, dict):
        return "{}"
    if isinstance(value, (list, tuple)):
        return "[]"
    return format_number(value)


def write_json(path, value):
    """Writes a summary as the command prints it."""
    pathlib.Path(path).write_text(format_json(value) + "\n")


def write_fuse_csv(path, result):
    """A FuseResult as the CSV `bmm fuse --truth` prints (view,w,x,y,z,error_deg, %.17g)."""
    lines = ["view,w,x,y,z" + (",error_deg" if result.error_deg is not None else "")]
    for i, view in enumerate(result.views):
        fields = [str(int(view))] + ["%.17g" % v for v in result.maps[i]]
        if result.error_deg is not None:
            fields.append("%.17g" % result.error_deg[i])
        lines.append(",".join(fields))
    pathlib.Path(path).write_text("\n".join(lines) + "\n")


def run_bmm(cli, *args, capture=False):
    """Runs the command; its stdout (text) if capture, else discarded."""
    r = subprocess.run([cli, *map(str, args)], check=True, text=True,
                       stdout=subprocess.PIPE if capture else subprocess.DEVNULL)
    return r.stdout if capture else None


def save(fig, path):
    """Writes the figure as PNG (the same bytes for the same figure and matplotlib) and closes it."""
    fig.savefig(path, dpi=DPI, metadata={"Software": None})
    width, height = fig.canvas.get_width_height()
    plt.close(fig)
    return width, height


# --- EGI (paper sec. II, Figs. 1-2; bmm/experiments/egi.hpp) --------------------------------------

def rotate_point(Q, p):
    """R(q) p for the rows q = (w, x, y, z) of Q: p + 2 w (v x p) + 2 v x (v x p), v = (x, y, z), the
    formula (and order of operations) of egi_histogram."""
    v = Q[:, 1:]
    t = 2 * np.cross(v, p)
    return p + Q[:, :1] * t + np.cross(v, t)


def egi_histogram(Q, point=POINT, bins=BINS):
    """The EGI of rotations Q (n, 4) as bmm::egi_histogram computes it: p normalized, R(q) p counted on
    the equal-area grid (columns of longitude phi = atan2(y, x) from -pi, bands of equal z from the
    north, each bin 4 pi / (LON LAT) sr); density f_b = count_b / (n Omega), in 1/sr."""
    lon, lat = bins
    p = np.asarray(point, float)
    p = p / np.linalg.norm(p)
    u = rotate_point(Q, p)
    zu = u[:, 2] / np.linalg.norm(u, axis=1)
    z = np.where(np.isnan(zu), -1.0, np.clip(zu, -1.0, 1.0))
    row = np.minimum(lat - 1, ((1 - z) / 2 * lat).astype(np.int64))
    phi = np.arctan2(u[:, 1], u[:, 0])
    phi = np.where(np.isnan(phi), math.pi, phi)
    col = np.minimum(lon - 1, ((phi + math.pi) / (2 * math.pi) * lon).astype(np.int64))
    counts = np.bincount(row * lon + col, minlength=lon * lat).reshape(lat, lon)
    omega = 4 * math.pi / (lon * lat)
    density = counts * (1 / (len(Q) * omega))
    return {"point": p, "samples": len(Q), "bins": bins, "omega": omega, "counts": counts, "density": density}


def bin_center(h, row, col):
    """The unit vector at the centre of a bin (EgiGrid::bin_center)."""
    lon, lat = h["bins"]
    z = 1 - 2 * (row + 0.5) / lat
    phi = -math.pi + 2 * math.pi * (col + 0.5) / lon
    s = math.sqrt(max(0.0, 1 - z * z))
    return [s * math.cos(phi), s * math.sin(phi), z]


def egi_summary(h, components, input_components, output, sphere_output, size, reduction=None):
    """The JSON summary of `bmm egi` for our histogram (plus the sphere picture's name)."""
    peak = int(np.argmax(h["counts"]))  # the first of equals, as EgiHistogram::peak_bin
    row, col = divmod(peak, h["bins"][0])
    summary = {} if reduction is None else {"reduction": reduction}
    summary.update({
        "output": output, "sphere_output": sphere_output, "width": size[0], "height": size[1],
        "samples": h["samples"], "components": components, "input_components": input_components,
        "point": [float(v) for v in h["point"]], "bins": list(h["bins"]), "bin_solid_angle": h["omega"],
        "peak_direction": bin_center(h, row, col), "peak_density": float(h["density"][row, col]),
        "peak_count": int(h["counts"][row, col])})
    return summary


def check_against_cli(cli, work, input_json, reduce_to, summary):
    """Runs `bmm egi` on the same input and compares its summary with ours: the same samples give the
    same peak bin and count (exactly) and the same merge costs (ours from entropies, to 1e-9)."""
    args = ["egi", input_json, "-n", SAMPLES, "--seed", SEED, "-o", os.path.join(work, "check.png")]
    if reduce_to is not None:
        args += ["--reduce", reduce_to]
    theirs = json.loads(run_bmm(cli, *args, capture=True))
    for key in ("samples", "components", "input_components", "point", "bins", "bin_solid_angle",
                "peak_direction", "peak_density", "peak_count"):
        if theirs[key] != summary[key]:
            CHECK_FAILURES.append(f"{summary['output']}: {key} {summary[key]} != bmm egi's {theirs[key]}")
    if reduce_to is not None:
        ours, cli_reduction = summary["reduction"], theirs["reduction"]
        for key in ("reducer", "input_components", "output_components", "merges"):
            if ours[key] != cli_reduction[key]:
                CHECK_FAILURES.append(f"{summary['output']}: reduction {key} {ours[key]} != {cli_reduction[key]}")
        if abs(ours["total_cost"] - cli_reduction["total_cost"]) > 1e-9:
            CHECK_FAILURES.append(f"{summary['output']}: total_cost {ours['total_cost']} != "
                                  f"{cli_reduction['total_cost']}")


def draw_egi_map(h, title, path):
    """The EGI as the equal-area map of `bmm egi`: the grid as an image, the Lambert cylindrical
    equal-area projection (x = longitude, y = z = sin(latitude); stretched in y, which keeps areas in
    proportion), north up; viridis, linear in the density from 0 to the peak (colour bar in 1/sr)."""
    fig, ax = plt.subplots(figsize=(9, 4.5), layout="constrained")
    peak = h["density"].max()
    image = ax.imshow(h["density"], cmap="viridis", vmin=0, vmax=peak, extent=(-180, 180, -1, 1),
                      origin="upper", interpolation="nearest", aspect="auto")
    ax.set_xticks(range(-180, 181, 60))
    ax.set_yticks([math.sin(math.radians(d)) for d in (-60, -30, 0, 30, 60)], ["-60", "-30", "0", "30", "60"])
    ax.set_xlabel("longitude (deg)")
    ax.set_ylabel("latitude (deg)")
    ax.set_title(title)
    fig.colorbar(image, ax=ax, label="density (1/sr)", pad=0.02)
    return save(fig, path)


def sphere_faces(bins):
    """The bins of the EGI grid as quadrilaterals on the unit sphere: (LAT * LON, 4, 3) corners and the
    unit face centres, in the histogram's row-major order."""
    lon, lat = bins
    z = 1 - 2 * np.arange(lat + 1) / lat
    phi = -math.pi + 2 * math.pi * np.arange(lon + 1) / lon
    s = np.sqrt(np.clip(1 - z * z, 0, None))
    corners = np.stack([np.outer(s, np.cos(phi)), np.outer(s, np.sin(phi)), np.outer(z, np.ones(lon + 1))], axis=-1)
    quads = np.stack([corners[:-1, :-1], corners[:-1, 1:], corners[1:, 1:], corners[1:, :-1]], axis=2)
    quads = quads.reshape(-1, 4, 3)
    centres = quads.mean(axis=1)
    return quads, centres / np.linalg.norm(centres, axis=1, keepdims=True)


def view_frame(elev, azim):
    """Unit vectors towards the viewer, screen right and screen up of an mplot3d view_init(elev, azim)."""
    e, a = math.radians(elev), math.radians(azim)
    towards = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    right = np.array([-math.sin(a), math.cos(a), 0.0])
    return towards, right, np.cross(towards, right)


def draw_sphere_panel(ax, quads, centres, rgba, elev, azim):
    """One view of the shaded sphere: the faces turned towards the viewer (the others are hidden),
    lit from the upper left of the viewer (ambient 0.55 + diffuse 0.45), the positive axes drawn
    (those not hidden and not pointing at the viewer)."""
    towards, right, up = view_frame(elev, azim)
    light = towards + 0.5 * up - 0.4 * right
    light /= np.linalg.norm(light)
    front = centres @ towards > -0.02
    shade = 0.55 + 0.45 * np.clip(centres[front] @ light, 0, None)
    face = rgba[front].copy()
    face[:, :3] *= shade[:, None]
    ax.computed_zorder = False
    # Not antialiased: antialiased neighbours leave seams of the background between them.
    ax.add_collection3d(Poly3DCollection(quads[front], facecolors=face, edgecolors="none", antialiased=False, zorder=1))
    for axis, name in enumerate("xyz"):
        e = np.eye(3)[axis]
        # Axes turned away from the viewer are hidden by the sphere; one towards the viewer is a dot.
        if -1e-9 < e @ towards < 0.99:
            ax.plot(*np.stack([e, 1.3 * e]).T, color="black", lw=1.2, zorder=2)
            ax.text(*(1.42 * e), name, ha="center", va="center", zorder=3)
    ax.view_init(elev=elev, azim=azim)
    ax.set_proj_type("ortho")
    ax.set_xlim(-1.1, 1.1), ax.set_ylim(-1.1, 1.1), ax.set_zlim(-1.1, 1.1)
    ax.set_box_aspect((1, 1, 1), zoom=1.4)
    ax.set_axis_off()


P_ELEVATION = math.degrees(math.asin(1 / math.sqrt(3)))  # p = (1,1,1)/sqrt 3 at the centre of the first view
SPHERE_VIEWS = ((P_ELEVATION, 45, "seen from p = (1, 1, 1)/sqrt 3"), (90, -90, "seen from above (+z)"))


def draw_egi_sphere(h, title, path):
    """The EGI on the 3-D sphere as the paper draws it: every bin of the equal-area grid a patch of
    the sphere in the colour of its density (viridis, 0 to the peak, the map's scale), shaded; two
    views, from p (p at the centre) and from above (the z axis, about which Fig. 1's k3 and Fig. 2's
    folds turn, at the centre). The map shows the whole sphere, these its northern part."""
    quads, centres = sphere_faces(h["bins"])
    peak = h["density"].max()
    norm = colors.Normalize(0, peak)
    rgba = cm.viridis(norm(h["density"].ravel()))
    fig = plt.figure(figsize=(9, 4.5))
    for i, (elev, azim, label) in enumerate(SPHERE_VIEWS):
        ax = fig.add_axes([0.01 + 0.43 * i, 0.07, 0.43, 0.8], projection="3d")
        draw_sphere_panel(ax, quads, centres, rgba, elev, azim)
        fig.text(0.225 + 0.43 * i, 0.03, label, ha="center", fontsize=10)
    fig.suptitle(title)
    bar = fig.add_axes([0.91, 0.14, 0.018, 0.68])
    fig.colorbar(cm.ScalarMappable(norm=norm, cmap="viridis"), cax=bar, label="density (1/sr)")
    return save(fig, path)


def egi_figure(name, title, distribution, input_components, cli, work, input_json, reduce_to=None, reduction=None):
    """Samples n rotations of the distribution, histograms them, draws the map and the sphere, writes
    the summary NAME.json and checks it against `bmm egi`."""
    Q = distribution.sample(SAMPLES, seed=SEED)
    h = egi_histogram(Q)
    size = draw_egi_map(h, title, f"{name}.png")
    draw_egi_sphere(h, title, f"{name}_sphere.png")
    components = 1 if isinstance(distribution, bmm.Bingham) else len(distribution)
    summary = egi_summary(h, components, input_components, f"{name}.png", f"{name}_sphere.png", size, reduction)
    write_json(f"{name}.json", summary)
    check_against_cli(cli, work, input_json, reduce_to, summary)


def columns(V):
    """A (4, 4) basis with columns v1..v4 from the JSON's list of columns."""
    return np.array(V, float).T


FIG1_V = [[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [1, 0, 0, 0]]  # v1, v2, v3 = (0,0,0,1), v4 = identity


def fig1(cli, work):
    """Paper Fig. 1: the effect of kappa_3. B(K, V) with K = (-900, -900, k3), k3 in {-900, -480, 0},
    v3 = (0, 0, 0, 1) (rotations about z), mode v4 the identity: a spot at p for k3 < 0, stretched
    along p's latitude circle as k3 grows, a full circle about z at k3 = 0."""
    for k3 in (-900, -480, 0):
        name = "fig1_k3_0" if k3 == 0 else f"fig1_k3_m{-k3}"
        input_json = os.path.join(work, "fig1.json")
        pathlib.Path(input_json).write_text(json.dumps({"kappa": [-900, -900, k3], "V": FIG1_V}))
        b = bmm.Bingham([-900, -900, k3], columns(FIG1_V))
        egi_figure(name, f"Fig. 1: k = (-900, -900, {k3}), v3 = (0,0,0,1)", b, 1, cli, work, input_json)


def quaternion_product(a, b):
    """The Hamilton product a b of two (w, x, y, z) lists."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return [w1*w2 - x1*x2 - y1*y2 - z1*z2, w1*x2 + x1*w2 + y1*z2 - z1*y2,
            w1*y2 - x1*z2 + y1*w2 + z1*x2, w1*z2 + x1*y2 - y1*x2 + z1*w2]


def fig2_mixture_json(path):
    """Writes the mixture of Fig. 2: component (j, s), j = 0..3 the fold, s = +-1, mode R_z(90 j + 10 s
    deg), K = (-600, -600, -150) with v3 the rotation about z (v_i = mode * e_i); fold weights 0.4,
    0.3, 0.2, 0.1 ("roughly" symmetric, so that the merge order is not decided by rounding), split
    0.6 / 0.4 within a fold."""
    components = []
    for j, fold in enumerate([0.4, 0.3, 0.2, 0.1]):
        for s, share in ((1, 0.6), (-1, 0.4)):
            t = math.radians(90 * j + 10 * s) / 2
            q = [math.cos(t), 0, 0, math.sin(t)]
            V = [quaternion_product(q, e) for e in ([0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1])] + [q]
            components.append({"weight": fold * share, "kappa": [-600, -600, -150], "V": V})
    with open(path, "w") as f:
        json.dump({"components": components}, f, indent=1)


def read_mixture(path):
    """A bmm.BinghamMixture from mixture JSON (weights, kappa, V as its list of columns)."""
    spec = json.load(open(path))["components"]
    return bmm.BinghamMixture([c["weight"] for c in spec],
                              [bmm.Bingham(c["kappa"], columns(c["V"])) for c in spec])


def same_component(a, b):
    """Whether two Binghams are the same bits (a component the reduction left as it was)."""
    return np.array_equal(a.kappa, b.kappa) and np.array_equal(a.V, b.V)


def merge_cost(before, after):
    """Runnalls' cost (eq. 14) of the merge that turned `before` into `after` (one component fewer):
    w_i (H_ij - H_i) + w_j (H_ij - H_j), H the entropies of the two merged components and of their
    moment-matched merge (the one component of `after` not in `before`)."""
    old = [i for i, c in enumerate(before.components) if not any(same_component(c, d) for d in after.components)]
    new = [c for c in after.components if not any(same_component(c, d) for d in before.components)]
    if len(old) != 2 or len(new) != 1:
        raise RuntimeError(f"fig2: the reduction to {len(after)} is not one merge of the mixture of {len(before)}")
    h = new[0].entropy()
    return sum(before.weights[i] * (h - before.components[i].entropy()) for i in old)


def fig2(cli, work):
    """Paper Fig. 2: Runnalls' reduction (eq. 14) of an 8-component mixture, roughly 4-fold symmetric
    about z with two components per fold, to N = 8, 7, ..., 1 components (bmm.reduce_runnalls, the
    reduction of `bmm egi --reduce N`). Greedy merging passes through the same mixtures whatever the
    target, so the reductions are the successive steps of one; the summed merge costs bound
    KL(8 components || N)."""
    fig2_mixture_json("fig2_mixture.json")
    mixture = read_mixture("fig2_mixture.json")
    previous, total = None, 0.0
    for n in range(8, 0, -1):
        reduced = bmm.reduce_runnalls(mixture, n)
        if previous is not None:
            total += merge_cost(previous, reduced)
        previous = reduced
        reduction = {"reducer": "runnalls", "input_components": len(mixture), "output_components": len(reduced),
                     "merges": len(mixture) - len(reduced), "total_cost": total}
        title = f"Fig. 2: reduced to {n} component{'' if n == 1 else 's'} (Runnalls)"
        egi_figure(f"fig2_reduce_{n}", title, reduced, len(mixture), cli, work, "fig2_mixture.json", n, reduction)


# --- MAP-error curves (paper Figs. 3-4; bmm plot-errors) -------------------------------------------

def sequential_mean(values):
    """The mean summed in order, the bits of `bmm plot-errors`' mean."""
    total = 0.0
    for v in values:  # in order, as bmm plot-errors sums
        total += float(v)
    return total / len(values)


def curve_summary(label, errors):
    """The per-curve summary of `bmm plot-errors`: mean and max error, and the paper's metric, the mean
    and max over the last ten views."""
    last = errors[-10:]
    return {"label": label, "points": len(errors), "mean_error_deg": sequential_mean(errors),
            "max_error_deg": max(0.0, float(np.max(errors))), "last10_mean_error_deg": sequential_mean(last),
            "last10_max_error_deg": max(0.0, float(np.max(last)))}


class PlainLogFormatter(LogFormatter):
    """Log-axis labels as plain numbers (0.6, 2, 100), on the ticks LogFormatter labels."""

    def __call__(self, x, pos=None):
        return f"{x:g}" if super().__call__(x, pos) else ""


def plot_errors(name, curves, title, log_y=False, legend="inside"):
    """MAP error (deg) over the views, one line with markers per curve (label, views, errors[, style]
    with style a dict of matplotlib line properties), as `bmm plot-errors` draws them: a logarithmic
    error axis if log_y (errors <= 0 clipped to the bottom), the legend inside (top right), below the
    plot (one row per curve) or none; writes NAME.png and NAME.json (the command's summary)."""
    rows = len(curves) if legend == "below" else 0
    fig, ax = plt.subplots(figsize=(8, 5 + 0.22 * rows), layout="constrained")
    palette = plt.get_cmap("tab20" if len(curves) > 10 else "tab10")
    for i, (label, views, errors, *style) in enumerate(curves):
        line = dict(marker="o", markersize=3, lw=1.4, color=palette(i % palette.N))
        line.update(*style)
        ax.plot(views, errors, label=label, **line)
    if log_y:
        ax.set_yscale("log", nonpositive="clip")
        # Plain numbers; under two decades some ticks between the decades are labelled too.
        ax.yaxis.set_major_formatter(PlainLogFormatter())
        ax.yaxis.set_minor_formatter(PlainLogFormatter(labelOnlyBase=False, minor_thresholds=(2, 0.5)))
    else:
        ax.set_ylim(bottom=0)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True, steps=[1, 2, 5, 10]))
    ax.grid(True, which="major", color="0.85")
    ax.set_xlabel("view")
    ax.set_ylabel("MAP error (deg)")
    ax.set_title(title)
    if legend == "inside":
        ax.legend(loc="upper right", fontsize=9)
    elif legend == "below":
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=1, fontsize=9, frameon=False)
    width, height = save(fig, f"{name}.png")
    summary = {"output": f"{name}.png", "width": width, "height": height,
               "curves": [curve_summary(c[0], c[2]) for c in curves]}
    write_json(f"{name}.json", summary)


def curve(label, result):
    """A curve of plot_errors from a FuseResult with truth."""
    return (label, result.views, result.error_deg)


def orientation_flag(truth):
    """The true orientation as `--truth W,X,Y,Z` gets it."""
    return [float(v) for v in truth]


def fig3_object(cli, work, obj):
    """One panel of Fig. 3 (paper Fig. 3): `bmm synth OBJ --seed 1`, fused by M+R (N_max 1, alpha (.95,
    .05), kappa -60) and SMC (M 100000, alpha (.9, .1), kappa -27), Table II's best, beside the raw
    measurement, the quaternion average and the histogram filter with M+R's p_G; for the filter also
    the 4-fold symmetric p_S (Table III) with SMC and the histogram filter."""
    d = os.path.join(work, obj)
    run_bmm(cli, "synth", obj, "--seed", SEED, "--out-dir", d)
    seq = os.path.join(d, "sequence.csv")
    truth = orientation_flag(json.load(open(os.path.join(d, "truth.json")))["orientation"])
    runs = {
        "mr": dict(model="gaussian", filter="mr", nmax=1, alpha=[0.95, 0.05], kappa=-60, seed=SEED),
        "smc": dict(model="gaussian", filter="smc", particles=100000, alpha=[0.9, 0.1], kappa=-27, seed=SEED),
        "raw": dict(filter="raw"),  # raw and average use no model (and no seed)
        "average": dict(filter="average"),
        "histogram": dict(model="gaussian", filter="histogram", alpha=[0.95, 0.05], kappa=-60),
    }
    if obj == "filter":
        sym = dict(model="symmetric", alpha=[0.45, 0.15, 0.15, 0.15, 0.1], kappa=-60)
        runs["smc_sym"] = dict(sym, filter="smc", particles=100000, seed=SEED)
        runs["histogram_sym"] = dict(sym, filter="histogram")
    results = {key: bmm.fuse(seq, truth=truth, full=True, **flags) for key, flags in runs.items()}
    out = pathlib.Path(f"fig3_{obj}")
    out.mkdir(exist_ok=True)
    for key, result in results.items():
        write_fuse_csv(out / f"{key}.csv", result)
    shutil.copy(os.path.join(d, "truth.json"), out / "truth.json")
    curves = [curve("raw measurement", results["raw"]), curve("quaternion average", results["average"]),
              curve("histogram (G=300000, k=-60)", results["histogram"]),
              curve("SMC (M=100000, k=-27)", results["smc"]), curve("M+R (Nmax=1, k=-60)", results["mr"])]
    if obj == "filter":
        curves.append(curve("SMC p_S (k=-60)", results["smc_sym"]))
        h, hs = results["histogram"], results["histogram_sym"]
        if np.array_equal(h.maps, hs.maps) and np.array_equal(h.error_deg, hs.error_deg):
            # The same grid rotation in every view: one curve, so that neither hides the other.
            curves[2] = curve("histogram p_G = p_S (G=300000, k=-60)", h)
        else:
            curves.append(curve("histogram p_S (k=-60)", hs))
    plot_errors(f"fig3_{obj}", curves, f"Fig. 3: {obj} (bmm synth {obj} --seed 1)", log_y=True, legend="below")


def fig3(cli, work):
    """Paper Fig. 3: MAP error over the views of the III-A sequences (valve, filter)."""
    for obj in ("valve", "filter"):
        fig3_object(cli, work, obj)


def per_view(results, statistic):
    """Per view, the statistic (statistics.fmean or median) of the error over the sequences."""
    errors = {}
    for r in results:
        for view, e in zip(r.views, r.error_deg):
            errors.setdefault(int(view), []).append(float(e))
    views = sorted(errors)
    return np.array(views), np.array([statistic(errors[v]) for v in views])


def fig4_object(cli, work, obj, particles):
    """One panel of Fig. 4 (paper Fig. 4): the 20 view-classification sequences of `bmm synth OBJ
    --seed 1` fused by SMC with the 28-direction view model (view kappa -27 for the bunny, -120 for
    the mug, as in the paper); and the baseline figure: per view the mean and the median over the 20
    sequences of SMC and of the histogram filter with the same model."""
    view_kappa = -27 if obj == "bunny" else -120
    d = os.path.join(work, obj)
    run_bmm(cli, "synth", obj, "--seed", SEED, "--out-dir", d)
    truths = json.load(open(os.path.join(d, "truth.json")))["sequences"]
    model = dict(model="views", directions=os.path.join(d, "directions.csv"), view_kappa=view_kappa)
    smc, histogram, curves = [], [], []
    for seq in sorted(pathlib.Path(d).glob("seq_*.csv")):
        index = seq.stem[len("seq_"):]
        truth = orientation_flag(truths[int(index)]["orientation"])
        smc.append(bmm.fuse(seq, filter="smc", particles=particles, truth=truth, seed=SEED, full=True, **model))
        histogram.append(bmm.fuse(seq, filter="histogram", truth=truth, full=True, **model))
        curves.append(curve(index, smc[-1]))
    plot_errors(f"fig4_{obj}", curves, f"Fig. 4: {obj}, 20 sequences (SMC, M={particles}, k={view_kappa})",
                legend=None)
    stats = []  # one colour per filter, the mean solid, the median dashed
    for color, label, results in (("C0", "SMC", smc), ("C1", "histogram (G=300000)", histogram)):
        for stat, f, ls in (("mean", statistics.fmean, "-"), ("median", statistics.median, "--")):
            stats.append((f"{label}, {stat} of 20", *per_view(results, f), dict(color=color, ls=ls)))
    plot_errors(f"fig4_{obj}_baselines", stats, f"Fig. 4: {obj}, SMC (M={particles}) vs histogram, k={view_kappa}",
                log_y=True)


def fig4(cli, work, particles):
    """Paper Fig. 4: MAP error over the views of the III-B view-classification sequences."""
    for obj in ("bunny", "mug"):
        fig4_object(cli, work, obj, particles)


def tracking(cli, work):
    """Beyond the paper: a tumbling valve (synth valve --seed 1 --views 40 --motion tumble, process
    kappa -2000, heavy noise, 10% outlier views), SMC and M+R (p_G, kappa -400, alpha (.9, .1)) with
    the prediction x_t = n_t o u_t o x_{t-1} against the same filters on the file without the motion
    columns (static), and the raw measurement."""
    d = os.path.join(work, "tracking")
    run_bmm(cli, "synth", "valve", "--seed", SEED, "--views", 40, "--motion", "tumble", "--process-kappa", -2000,
            "--noise", "heavy", "--outlier-fraction", 0.1, "--out-dir", d)
    seq, static = os.path.join(d, "sequence.csv"), os.path.join(d, "static.csv")
    with open(seq) as f, open(static, "w") as g:  # the first five columns: view, w, x, y, z
        g.writelines(",".join(line.rstrip("\n").split(",")[:5]) + "\n" for line in f)
    truth_file = os.path.join(d, "truth.csv")
    results = {}
    for filt in ("smc", "mr"):
        model = dict(model="gaussian", kappa=-400, alpha=[0.9, 0.1], filter=filt, truth_file=truth_file, seed=SEED)
        results[filt] = bmm.fuse(seq, process_kappa=-2000, full=True, **model)
        results[f"{filt}_static"] = bmm.fuse(static, full=True, **model)
    results["raw"] = bmm.fuse(seq, filter="raw", truth_file=truth_file, full=True)
    out = pathlib.Path("tracking_valve")
    out.mkdir(exist_ok=True)
    for key, result in results.items():
        write_fuse_csv(out / f"{key}.csv", result)
    for f in ("truth.csv", "truth.json"):
        shutil.copy(os.path.join(d, f), out / f)
    curves = [curve("raw measurement", results["raw"]), curve("SMC, static", results["smc_static"]),
              curve("M+R, static", results["mr_static"]),
              curve("SMC with prediction (KP=-2000, k=-400)", results["smc"]),
              curve("M+R with prediction (KP=-2000, k=-400)", results["mr"])]
    plot_errors("tracking_valve", curves, "Tracking: a tumbling valve (synth --seed 1)", log_y=True, legend="below")


# --- Driver ----------------------------------------------------------------------------------------

def import_bmm(cli):
    """The package bmm: as importable, else from <build>/python of the build whose tools/bmm `cli` is."""
    global bmm
    try:
        import bmm as package
    except ImportError:
        sys.path.insert(0, str(pathlib.Path(cli).parent.parent / "python"))
        import bmm as package
    bmm = package
    print(f"figures.py: bmm {bmm.__version__} from {pathlib.Path(bmm.__file__).parent}", file=sys.stderr)


def main(argv):
    if not 2 <= len(argv) <= 3:
        print(f"usage: {argv[0]} path/to/bmm [OUT_DIR]", file=sys.stderr)
        return 2
    cli = os.path.realpath(argv[1])
    default_out = pathlib.Path(__file__).resolve().parent.parent / "docs" / "figures"
    out = (pathlib.Path(argv[2]) if len(argv) == 3 else default_out).absolute()
    import_bmm(cli)
    particles = int(os.environ.get("FIG4_PARTICLES", "100000"))  # the paper's; 10000 for a quick run
    plt.style.use("default")
    out.mkdir(parents=True, exist_ok=True)
    os.chdir(out)  # outputs are named relative to OUT_DIR: the JSON summaries hold no absolute paths
    with tempfile.TemporaryDirectory() as work:
        for name, draw in (("Fig. 1", lambda: fig1(cli, work)), ("Fig. 2", lambda: fig2(cli, work)),
                           ("Fig. 3", lambda: fig3(cli, work)), ("Fig. 4", lambda: fig4(cli, work, particles)),
                           ("tracking", lambda: tracking(cli, work))):
            start = time.monotonic()
            draw()
            print(f"figures.py: {name} in {time.monotonic() - start:.1f} s", file=sys.stderr)
    for failure in CHECK_FAILURES:
        print(f"figures.py: differs from bmm egi: {failure}", file=sys.stderr)
    print(f"figures.py: {len(list(pathlib.Path('.').glob('*.png')))} PNGs in {out.resolve()}; EGIs "
          + ("differ from bmm egi" if CHECK_FAILURES else "agree with bmm egi"), file=sys.stderr)
    return 1 if CHECK_FAILURES else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
