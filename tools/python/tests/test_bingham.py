"""The Bingham part of the Python package against independent computations: the normalizer as a
one-dimensional quadrature (the two circle integrals of S^3 in Hopf-like coordinates done in closed
form with numpy's Bessel I0), its gradient by central differences, densities by their formula, and
Monte-Carlo estimates with their standard errors (critical value: 5 standard errors, a false alarm
below 1e-6 per check). Seeded throughout.
"""

import io
import json
import os
import subprocess

import numpy as np
import pytest

import bmm

SIGMAS = 5.0


def log_normalizer_quadrature(k):
    """log F(k1, k2, k3) by x = (cos e cos a, cos e sin a, sin e cos b, sin e sin b) on S^3,
    dS = sin e cos e de da db: the a and b integrals are 2 pi exp(c (z1 + z2) / 2) I0(c (z1 - z2) / 2)
    with c = cos^2 e (and sin^2 e, z3, z4 = 0 for b); the e integral by 400-point Gauss-Legendre."""
    z = np.array([k[0], k[1], k[2], 0.0])
    nodes, weights = np.polynomial.legendre.leggauss(400)
    e = (nodes + 1) * np.pi / 4
    c, s = np.cos(e) ** 2, np.sin(e) ** 2

    def circle(t, za, zb):
        return 2 * np.pi * np.exp(t * (za + zb) / 2) * np.i0(t * (za - zb) / 2)

    f = np.sin(e) * np.cos(e) * circle(c, z[0], z[1]) * circle(s, z[2], z[3])
    return np.log(np.sum(weights * f) * np.pi / 4)


GRID = [(0, 0, 0), (-1, -2, -3), (-0.5, 0, -4), (-10, -10, -10), (-30, -5, -0.1), (-40, -40, 0)]


@pytest.mark.parametrize("k", GRID)
def test_log_normalizer_matches_quadrature(k):
    assert bmm.log_normalizer(k) == pytest.approx(log_normalizer_quadrature(k), abs=1e-11)


def test_log_normalizer_rows_equal_single_calls_and_shapes():
    rng = np.random.default_rng(1)
    K = -rng.uniform(0, 50, size=(1000, 3))
    out = bmm.log_normalizer(K)
    assert out.shape == (1000,) and out.dtype == np.float64
    assert isinstance(bmm.log_normalizer(K[0]), float)
    assert np.array_equal(out, np.array([bmm.log_normalizer(k) for k in K]))
    f, g = bmm.log_normalizer_derivatives(K)
    assert f.shape == (1000,) and g.shape == (1000, 3)
    assert np.array_equal(f, out)
    f0, g0 = bmm.log_normalizer_derivatives(K[0])
    assert isinstance(f0, float) and g0.shape == (3,)
    assert np.array_equal(g0, g[0])
    assert bmm.log_normalizer(np.zeros((0, 3))).shape == (0,)


@pytest.mark.parametrize("k", GRID[1:])
def test_log_normalizer_gradient_matches_central_differences(k):
    _, g = bmm.log_normalizer_derivatives(k)
    h = 1e-5

    def f(i, step):
        x = np.array(k, float)
        x[i] += step
        return bmm.log_normalizer(x)

    for i in range(3):
        if k[i] + h <= 0:  # central, O(h^2)
            fd = (f(i, h) - f(i, -h)) / (2 * h)
        else:  # at k = 0 (the range's edge): one-sided, also O(h^2)
            fd = (3 * f(i, 0) - 4 * f(i, -h) + f(i, -2 * h)) / (2 * h)
        assert g[i] == pytest.approx(fd, rel=1e-6, abs=1e-9)


def random_basis(rng):
    q, _ = np.linalg.qr(rng.normal(size=(4, 4)))
    return q


def test_bingham_attributes_and_log_density_formula():
    rng = np.random.default_rng(2)
    V = random_basis(rng)
    b = bmm.Bingham([-3, -20, -7], V)
    assert np.array_equal(b.kappa, [-20, -7, -3])  # sorted ascending with V's columns
    Vs = b.V
    assert np.allclose(np.abs(np.sum(Vs * V[:, [1, 2, 0, 3]], axis=0)), 1, atol=1e-12)
    assert np.allclose(np.abs(b.mode @ V[:, 3]), 1, atol=1e-12)
    assert b.log_normalizer == pytest.approx(log_normalizer_quadrature([-20, -7, -3]), abs=1e-11)
    m = b.moments()
    assert m.shape == (4,) and m.sum() == pytest.approx(1, abs=1e-14)
    _, g = bmm.log_normalizer_derivatives(b.kappa)
    assert np.allclose(m[:3], g, atol=1e-14)
    Q = rng.normal(size=(1001, 4))
    Q /= np.linalg.norm(Q, axis=1, keepdims=True)
    expected = ((Q @ Vs[:, :3]) ** 2) @ b.kappa - b.log_normalizer
    got = b.log_density(Q)
    assert got.shape == (1001,) and got.dtype == np.float64
    assert np.allclose(got, expected, atol=1e-12)
    got32 = b.log_density(Q.astype(np.float32))
    assert got32.dtype == np.float32
    assert np.allclose(got32, expected, atol=1e-4)
    assert b.log_density(Q[3]) == pytest.approx(expected[3], abs=1e-12)
    assert np.allclose(b.parameter_matrix(), Vs @ np.diag([*b.kappa, 0]) @ Vs.T, atol=1e-12)
    assert np.allclose(b.scatter(), Vs @ np.diag(m) @ Vs.T, atol=1e-14)


def test_density_integrates_to_one_and_entropy_kl_by_monte_carlo():
    rng = np.random.default_rng(3)
    a = bmm.Bingham([-8, -4, -1], random_basis(rng))
    b = bmm.Bingham([-2, -2, -6], random_basis(rng))
    # Uniform points on S^3: E_uniform[p] * area = 1.
    n = 400_000
    U = rng.normal(size=(n, 4))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    p = np.exp(a.log_density(U)) * 2 * np.pi**2
    assert abs(p.mean() - 1) < SIGMAS * p.std() / np.sqrt(n)
    # Entropy -E_a[log a] and KL E_a[log a - log b] on a's own samples.
    X = a.sample(n, seed=5)
    la, lb = a.log_density(X), b.log_density(X)
    assert abs(-la.mean() - a.entropy()) < SIGMAS * la.std() / np.sqrt(n)
    d = la - lb
    assert abs(d.mean() - bmm.kl_divergence(a, b)) < SIGMAS * d.std() / np.sqrt(n)
    assert bmm.kl_divergence(a, a) == pytest.approx(0, abs=1e-12)


@pytest.mark.parametrize("method", ["exact", "mh"])
def test_samples_have_the_moments_and_repeat_for_a_seed(method):
    rng = np.random.default_rng(4)
    b = bmm.Bingham([-30, -10, -2], random_basis(rng))
    n = 200_000
    X = b.sample(n, seed=11, method=method)
    assert X.shape == (n, 4) and X.dtype == np.float64
    assert np.allclose(np.linalg.norm(X, axis=1), 1, atol=1e-12)
    proj = (X @ b.V) ** 2  # (v_i . x)^2 per sample
    # MH samples are correlated: allow for it with thinned standard errors (every 10th sample).
    se = proj[::10].std(axis=0) / np.sqrt(n / 10) if method == "mh" else proj.std(axis=0) / np.sqrt(n)
    assert np.all(np.abs(proj.mean(axis=0) - b.moments()) < SIGMAS * se)
    assert np.array_equal(X, b.sample(n, seed=11, method=method))
    assert not np.array_equal(X[:10], b.sample(10, seed=12, method=method))


def test_fit_bingham_matches_the_sample_scatter_and_weights():
    rng = np.random.default_rng(5)
    b = bmm.Bingham([-40, -12, -3], random_basis(rng))
    X = b.sample(100_000, seed=3)
    fit = bmm.fit_bingham(X)
    # The ML fit's moments are the eigenvalues of the sample scatter (its defining equations).
    S = X.T @ X / len(X)
    assert np.allclose(np.sort(fit.moments()), np.sort(np.linalg.eigvalsh(S)), atol=1e-9)
    assert np.allclose(fit.kappa, b.kappa, rtol=0.05)
    # Integer weights equal repeated rows.
    w = rng.integers(0, 3, size=500).astype(float)
    fw = bmm.fit_bingham(X[:500], weights=w)
    fr = bmm.fit_bingham(np.repeat(X[:500], w.astype(int), axis=0))
    assert np.allclose(fw.kappa, fr.kappa, rtol=1e-9)


def test_multiply_is_the_normalized_product():
    rng = np.random.default_rng(6)
    a = bmm.Bingham([-5, -3, -1], random_basis(rng))
    b = bmm.Bingham([-9, -2, -2], random_basis(rng))
    p, log_integral = bmm.multiply(a, b)
    Q = rng.normal(size=(1000, 4))
    Q /= np.linalg.norm(Q, axis=1, keepdims=True)
    # log p = log a + log b - log Int a b, at every point.
    assert np.allclose(p.log_density(Q), a.log_density(Q) + b.log_density(Q) - log_integral, atol=1e-10)
    # Int a b dS = area * E_uniform[a b], Monte Carlo.
    n = 400_000
    U = rng.normal(size=(n, 4))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    ab = np.exp(a.log_density(U) + b.log_density(U)) * 2 * np.pi**2
    assert abs(ab.mean() - np.exp(log_integral)) < SIGMAS * ab.std() / np.sqrt(n)


def test_bad_input_raises_value_error_naming_the_problem():
    b = bmm.Bingham([-1, -2, -3], np.eye(4))
    cases = [
        (lambda: bmm.log_normalizer([1, 0, 0]), "row 0 has k1"),
        (lambda: bmm.log_normalizer([[0, 0]]), "shape (1, 2)"),
        (lambda: bmm.log_normalizer([np.nan, 0, 0]), "not finite"),
        (lambda: bmm.log_normalizer(["a", "b", "c"]), "not a real number type"),
        (lambda: bmm.log_normalizer([-2e12, 0, 0]), "expected concentrations in"),
        (lambda: bmm.Bingham([1, -1, -1], np.eye(4)), "positive"),
        (lambda: bmm.Bingham([-1, -1, -1], np.ones((4, 4))), "not orthonormal"),
        (lambda: bmm.Bingham([-1, -1], np.eye(4)), "kappa: shape (2,)"),
        (lambda: bmm.Bingham([-1, -1, -1], np.eye(3)), "V: shape (3, 3)"),
        (lambda: b.log_density(np.ones((2, 4))), "row 0 has norm 2"),
        (lambda: b.log_density(np.ones((2, 3))), "Q: shape (2, 3)"),
        (lambda: b.log_density([[np.nan, 0, 0, 1]]), "not finite"),
        (lambda: b.sample(3, method="gibbs"), "'gibbs' is not one of exact, mh"),
        (lambda: bmm.fit_bingham(np.ones((3, 4))), "norm"),
        (lambda: bmm.fit_bingham(b.sample(10), weights=[1, 2]), "weights: shape (2,)"),
        (lambda: bmm.fit_bingham(b.sample(3), weights=[1, -1, 1]), "weight"),
    ]
    for call, words in cases:
        with pytest.raises(ValueError, match=None) as info:
            call()
        assert words in str(info.value), (words, str(info.value))


def test_threads_run_side_by_side_with_the_gil_released(in_threads):
    b = bmm.Bingham([-50, -20, -5], np.eye(4))
    expected = [b.sample(200_000, seed=s) for s in range(4)]
    results = in_threads(lambda i: b.sample(200_000, seed=i), 4)
    for got, want in zip(results, expected):
        assert np.array_equal(got, want)


def test_log_density_blocks_name_the_first_bad_row_and_take_rows_at_the_tolerance():
    b = bmm.Bingham([-40, -12, -3], np.eye(4))
    Q = b.sample(20000, seed=4)  # several TBB blocks of rows
    expected = b.log_density(Q)
    for bad in (0, 4095, 4096, 12345, 19999):
        for value in (np.nan, np.inf, 2.0):
            R = Q.copy()
            R[bad, bad % 4] = value
            with pytest.raises(ValueError, match=f"row {bad} (has norm|is not finite)"):
                b.log_density(R)
    R = Q.copy()
    # |q| = 1 + 1e-6 - 1e-13: inside the tolerance 1e-6 but outside the band of the one-pass check
    # (kUnitBandHigh), so the exact per-row check decides, and takes them.
    R[[7, 19999]] *= 1 + 1e-6 - 1e-13
    got = b.log_density(R)
    assert np.all(np.isfinite(got))
    keep = np.ones(len(Q), bool)
    keep[[7, 19999]] = False
    np.testing.assert_array_equal(got[keep], expected[keep])  # element-wise: blocks change no bits
    # The same rows one at a time (the single-row path) give the same bits as the blocked call.
    np.testing.assert_array_equal([b.log_density(q) for q in R[:5]], got[:5])


def test_out_arrays_are_filled_in_place_and_checked():
    b = bmm.Bingham([-40, -12, -3], np.eye(4))
    m = bmm.BinghamMixture([0.3, 0.7], [b, bmm.Bingham([-5, -5, -5], np.eye(4))])
    Q = b.sample(5000, seed=2)
    out = np.empty(5000)
    assert b.log_density(Q, out=out) is out and np.array_equal(out, b.log_density(Q))
    assert m.log_density(Q, out=out) is out and np.array_equal(out, m.log_density(Q))
    out32 = np.empty(5000, dtype=np.float32)
    Q32 = Q.astype(np.float32)
    assert b.log_density(Q32, out=out32) is out32 and np.array_equal(out32, b.log_density(Q32))
    rows = np.empty((5000, 4))
    assert b.sample(5000, seed=9, out=rows) is rows and np.array_equal(rows, b.sample(5000, seed=9))
    assert m.sample(5000, seed=9, out=rows) is rows and np.array_equal(rows, m.sample(5000, seed=9))
    for call, words in [
        (lambda: b.log_density(Q, out=np.empty(4999)), r"out: shape \(4999,\); expected \(5000,\)"),
        (lambda: b.log_density(Q, out=out32), "out: dtype float32; expected float64"),
        (lambda: b.log_density(Q, out=np.empty((5000, 2))[:, 0]), "writable contiguous"),
        (lambda: b.log_density(Q, out=[0.0] * 5000), "expected a numpy array"),
        (lambda: b.log_density(Q[0], out=out), "single quaternion"),
        (lambda: b.sample(10, out=np.empty((10, 3))), r"out: shape \(10, 3\); expected \(10, 4\)"),
        (lambda: m.sample(10, out=np.empty((10, 4), dtype=np.float32)), "expected float64"),
    ]:
        with pytest.raises(ValueError, match=words):
            call()


@pytest.mark.parametrize("method", ["exact", "mh"])
def test_samples_equal_the_command_lines(method, tmp_path):
    """Bingham.sample writes each 4096-sample block as rows while it is in cache; its draws are the
    library's: `bmm sample` (the C++ call over all n, its CSV in round-trip digits) gives the same
    bits, over whole blocks and a tail."""
    cli = os.environ.get("BMM_CLI")
    if not cli:
        pytest.skip("the bmm command is not known (BMM_CLI, set by CTest)")
    rng = np.random.default_rng(5)
    b = bmm.Bingham([-25, -8, -1], random_basis(rng))
    path = tmp_path / "b.json"
    path.write_text(json.dumps({"kappa": b.kappa.tolist(), "V": b.V.T.tolist()}))
    n = 3 * 4096 + 77
    run = subprocess.run([cli, "sample", str(path), "-n", str(n), "--seed", "21", "--method", method],
                         capture_output=True, text=True, check=True)
    expected = np.loadtxt(io.StringIO(run.stdout), delimiter=",", skiprows=1)
    X = b.sample(n, seed=21, method=method)
    assert expected.shape == X.shape
    assert np.array_equal(X, expected)
