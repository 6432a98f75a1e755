"""Mixtures, measurement models and filters from Python against independent computations: the
mixture density as numpy's log-sum-exp of its components, p_G by its closed form in z o q*, the
mixture's second moment and normalization by Monte Carlo (5 standard errors), the MAP against the
best of a fresh sample, and the filters on seeded synthetic sequences (MAP within a few degrees).
"""

import numpy as np
import pytest

import bmm

SIGMAS = 5.0


def qmul(a, b):
    """Hamilton product of (..., 4) arrays (w, x, y, z)."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def conj(q):
    return q * np.array([1, -1, -1, -1])


def angle_deg(p, q):
    return np.degrees(2 * np.arccos(np.clip(np.abs(np.sum(p * q, axis=-1)), 0, 1)))


def random_units(rng, n):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def random_basis(rng):
    return np.linalg.qr(rng.normal(size=(4, 4)))[0]


def test_mixture_density_is_the_log_sum_exp_of_its_components():
    rng = np.random.default_rng(10)
    comps = [bmm.Bingham(-rng.uniform(0, 30, 3), random_basis(rng)) for _ in range(5)]
    w = rng.uniform(0.1, 1, 5)
    w /= w.sum()
    m = bmm.BinghamMixture(w, comps)
    assert len(m) == 5 and np.allclose(m.weights, w, atol=1e-15)
    Q = random_units(rng, 777)
    per = np.stack([np.log(wi) + c.log_density(Q) for wi, c in zip(w, comps)])
    top = per.max(axis=0)
    expected = top + np.log(np.exp(per - top).sum(axis=0))
    assert np.allclose(m.log_density(Q), expected, atol=1e-12)
    assert np.allclose(m.log_density(Q.astype(np.float32)), expected, atol=2e-4)
    # Normalized: area * E_uniform[p] = 1; second moment of its samples = sum_i w_i scatter_i.
    n = 300_000
    p = np.exp(m.log_density(random_units(rng, n))) * 2 * np.pi**2
    assert abs(p.mean() - 1) < SIGMAS * p.std() / np.sqrt(n)
    X = m.sample(n, seed=4)
    outer = X[:, :, None] * X[:, None, :]
    S = sum(wi * c.scatter() for wi, c in zip(w, comps))
    assert np.all(np.abs(outer.mean(axis=0) - S) < SIGMAS * outer.std(axis=0) / np.sqrt(n) + 1e-15)
    assert np.array_equal(X, m.sample(n, seed=4))


def test_map_estimate_beats_a_fresh_sample_and_products_are_normalized():
    rng = np.random.default_rng(11)
    a = bmm.BinghamMixture([0.7, 0.3], [bmm.Bingham([-50, -20, -5], random_basis(rng)),
                                        bmm.Bingham([-80, -80, -10], random_basis(rng))])
    e = a.map_estimate(samples=50000, seed=3)
    assert e.mode.shape == (4,) and abs(np.linalg.norm(e.mode) - 1) < 1e-12 and e.mode[0] >= 0
    assert e.log_density == pytest.approx(a.log_density(e.mode), abs=1e-9)
    fresh = a.sample(200_000, seed=9)
    assert e.log_density >= a.log_density(fresh).max() - 1e-9
    b = bmm.BinghamMixture([0.5, 0.5], [bmm.Bingham([-9, -3, -1], random_basis(rng)),
                                        bmm.Bingham([-2, -2, -2], random_basis(rng))])
    p = bmm.multiply(a, b)
    assert len(p) == 4
    Q = random_units(rng, 500)
    d = p.log_density(Q) - a.log_density(Q) - b.log_density(Q)
    assert np.ptp(d) < 1e-9  # p = a b / Int a b: a constant offset


def test_gaussian_model_is_the_closed_form_in_z_q_conjugate():
    rng = np.random.default_rng(12)
    kappa, alpha = -120.0, (0.9, 0.1)
    model = bmm.GaussianMeasurementModel(kappa=kappa, alpha=alpha)
    z = random_units(rng, 1)[0]
    m = model.measurement_mixture(z)
    Q = np.concatenate([random_units(rng, 300), qmul(bmm.gaussian_noise(-400).sample(300, seed=2), z)])
    w = qmul(z, conj(Q))  # w = z o q*, the noise
    log_f = bmm.log_normalizer([kappa] * 3)
    expected = np.log(alpha[0] * np.exp(kappa * (1 - w[:, 0] ** 2) - log_f) + alpha[1] / (2 * np.pi**2))
    assert np.allclose(m.log_density(Q), expected, atol=1e-11)


@pytest.mark.parametrize("group", ["D2", "O", "I"])
def test_symmetric_model_is_invariant_under_its_group(group):
    rng = np.random.default_rng(13)
    G = bmm.symmetry_group(group, [0, 1, 1], [1, 0, 0])
    assert bmm.check_symmetry_group(G) == ""
    order = {"D2": 4, "O": 24, "I": 60}[group]
    model = bmm.SymmetricMeasurementModel(kappa=-60, symmetry_group=group, symmetry_axis=[0, 1, 1],
                                          alpha=[0.9 / order] * order + [0.1])
    assert model.symmetry_group.shape == (order, 4)
    z = random_units(rng, 1)[0]
    m = model.measurement_mixture(z)
    Q = random_units(rng, 200)
    base = m.log_density(Q)
    for s in G:
        assert np.max(np.abs(m.log_density(qmul(Q, s)) - base)) < 1e-12
    assert bmm.default_symmetric_alpha(order)[0] == 0.45
    by_rows = bmm.SymmetricMeasurementModel(kappa=-60, symmetry_rotations=G, alpha=[0.9 / order] * order + [0.1])
    assert np.array_equal(by_rows.measurement_mixture(z).log_density(Q), base)  # the group as rows: the same model


def test_filters_find_the_truth_repeat_for_a_seed_and_thread_count():
    rng = np.random.default_rng(14)
    truth = random_units(rng, 1)[0]
    noise = bmm.gaussian_noise(-600).sample(15, seed=5)
    views = qmul(noise, truth)
    model = bmm.GaussianMeasurementModel(kappa=-300, alpha=[0.95, 0.05])

    def run(make):
        f = make()
        for z in views:
            s = f.step(model.measurement_mixture(z))
        return f, s

    smc, s = run(lambda: bmm.SmcFilter(particles=20000, seed=7, threads=1))
    assert s.step == 15 and s.threads_used == 1 and smc.steps == 15
    assert smc.particles.shape == (20000, 4)
    assert angle_deg(smc.map_estimate(seed=1).mode, truth) < 2.0
    smc2, s2 = run(lambda: bmm.SmcFilter(particles=20000, seed=7, threads=2))
    assert np.array_equal(smc.particles, smc2.particles)
    assert np.array_equal(smc.posterior.weights, smc2.posterior.weights)
    mr, _ = run(lambda: bmm.MultiplyReduceFilter(n_max=5))
    assert len(mr.posterior) <= 5
    reserved, _ = run(lambda: bmm.MultiplyReduceFilter(n_max=5, measurement_capacity=2))  # the same posterior
    assert np.array_equal(reserved.posterior.weights, mr.posterior.weights)
    assert angle_deg(mr.map_estimate(seed=1).mode, truth) < 2.0
    # A known rotation moves the M+R posterior exactly: its density at u o q is the old one at q.
    u = random_units(rng, 1)[0]
    before = mr.posterior
    mr.predict(u)
    Q = random_units(rng, 100)
    assert np.allclose(mr.posterior.log_density(qmul(u, Q)), before.log_density(Q), atol=1e-9)
    mr.reset()
    assert mr.steps == 0


def test_filters_in_python_threads_give_the_sequential_results(in_threads):
    model = bmm.GaussianMeasurementModel()
    zs = qmul(bmm.gaussian_noise(-300).sample(5, seed=1), np.array([0.5, 0.5, 0.5, 0.5]))

    def run(seed):
        f = bmm.SmcFilter(particles=30000, seed=seed)
        for z in zs:
            f.step(model.measurement_mixture(z))
        return f.particles

    expected = [run(s) for s in range(3)]
    results = in_threads(run, 3)
    for got, want in zip(results, expected):
        assert np.array_equal(got, want)


def test_bad_input_raises_value_error():
    model = bmm.GaussianMeasurementModel()
    cases = [
        (lambda: bmm.SmcFilter(particles=0), "particles"),
        (lambda: bmm.SmcFilter(weighting_precision="half"), "'half' is not one of float32, float64"),
        (lambda: bmm.MultiplyReduceFilter(n_max=0), "n_max"),
        (lambda: bmm.MultiplyReduceFilter(n_max=2**20, measurement_capacity=2**10), "measurement_capacity"),
        (lambda: model.measurement_mixture([1, 1, 0, 0]), "norm"),
        (lambda: model.measurement_mixture([1, 0, 0]), "z: shape (3,)"),
        (lambda: bmm.GaussianMeasurementModel(kappa=5), "kappa = 5 must be < 0"),
        (lambda: bmm.GaussianMeasurementModel(alpha=[0.5, 0.6]), "alpha sums to 1.1"),
        (lambda: bmm.SymmetricMeasurementModel(symmetry_group="Q"), "is not known"),
        (lambda: bmm.SymmetricMeasurementModel(folds=3, symmetry_group="O"), "exclude each other"),
        (lambda: bmm.SymmetricMeasurementModel(symmetry_rotations=[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]),
         "[1] o [2] = (0, 0, 0, 1) is not one of its rotations"),
        (lambda: bmm.SymmetricMeasurementModel(symmetry_group="D2", alpha=[0.5, 0.5]), "alpha has 2 weights; expected 5"),
        (lambda: bmm.ViewClassificationModel([[0, 0, 2]]), "norm"),
        (lambda: bmm.BinghamMixture([0.5], [bmm.Bingham(), bmm.Bingham()]), "weights: shape (1,)"),
        (lambda: bmm.BinghamMixture([0.5, 0.6], [bmm.Bingham(), bmm.Bingham()]), "sum"),
        (lambda: bmm.SmcFilter(particles=100).predict([2, 0, 0, 0]), "norm"),
    ]
    for call, words in cases:
        with pytest.raises(ValueError) as info:
            call()
        assert words in str(info.value), (words, str(info.value))
