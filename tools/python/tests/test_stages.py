"""Stages written in Python, passed to the filters: a sampler and a reducer that call the built-in
ones give the built-in filters' bits (the plumbing adds nothing); a pruning reducer against the top
weights of the exact product computed here; a single-Bingham fitter and a multinomial resampler
written in numpy, their inputs checked (unit particles, copy counts summing to M, the effective
sample size the filter reports against (sum w)^2 / sum w^2 of the log-weights the stage saw); bad
stage output and stage exceptions raise with the filter's state kept.
"""
import numpy as np
import pytest

import bmm

MODEL = bmm.GaussianMeasurementModel(kappa=-60)
VIEWS = bmm.gaussian_noise(-300).sample(6, seed=2)  # noisy views of the identity


def measurements():
    return [MODEL.measurement_mixture(z) for z in VIEWS]


def run(f):
    maps = []
    for m in measurements():
        f.step(m)
        maps.append(f.map_estimate(samples=5000, seed=1).mode)
    return np.array(maps)


def angle_deg(p, q):
    return np.degrees(2 * np.arccos(np.clip(abs(np.dot(p, q)), 0, 1)))


class BuiltinSampler:
    def sample(self, posterior, n, seed):
        return posterior.sample(n, seed)


class BuiltinReducer:
    def reduce(self, mixture, n_max):
        return bmm.reduce_runnalls(mixture, n_max)


class Pruning:
    """Keeps the n_max heaviest components, renormalized."""

    def __init__(self):
        self.calls = 0

    def reduce(self, mixture, n_max):
        self.calls += 1
        keep = np.argsort(-mixture.weights, kind="stable")[:n_max]
        w = mixture.weights[keep]
        return bmm.BinghamMixture(w / w.sum(), [mixture.components[i] for i in keep])


class SingleBingham:
    """The ML Bingham of the weighted resampled set (one component)."""

    max_components = 1

    def __init__(self):
        self.seen = []

    def fit(self, samples, weights, seed):
        self.seen.append((samples.copy(), None if weights is None else weights.copy(), seed))
        return bmm.BinghamMixture([1.0], [bmm.fit_bingham(samples, weights)])


class Multinomial:
    def __init__(self):
        self.seen = []

    def resample(self, particles, log_weights, seed):
        self.seen.append(log_weights.copy())
        w = np.exp(log_weights - log_weights.max())
        return np.random.default_rng(seed).multinomial(len(w), w / w.sum())


@pytest.mark.parametrize("threads", [1, 2])
def test_a_python_sampler_calling_the_builtin_gives_the_builtin_bits(threads):
    expected = run(bmm.SmcFilter(particles=20000, seed=3, threads=threads))
    got = run(bmm.SmcFilter(particles=20000, seed=3, threads=threads, sampler=BuiltinSampler()))
    np.testing.assert_array_equal(got, expected)


def test_a_python_reducer_calling_the_builtin_gives_the_builtin_bits():
    expected = run(bmm.MultiplyReduceFilter(n_max=5))
    np.testing.assert_array_equal(run(bmm.MultiplyReduceFilter(n_max=5, reducer=BuiltinReducer())), expected)


def test_a_pruning_reducer_keeps_the_heaviest_components_of_the_exact_product():
    pruning = Pruning()
    f = bmm.MultiplyReduceFilter(n_max=3, reducer=pruning)
    ms = measurements()
    f.step(ms[0])
    for m in ms[1:]:
        prior = f.posterior
        f.step(m)
        product = bmm.multiply(prior, m)  # exact weights (eq. 13), 3 x 2 components
        top = np.sort(product.weights)[::-1][:3]
        np.testing.assert_allclose(np.sort(f.posterior.weights)[::-1], top / top.sum(), rtol=1e-12)
    assert pruning.calls == len(ms) and f.last_summary.components == 3
    assert angle_deg(f.map_estimate(seed=1).mode, [1, 0, 0, 0]) < 5


def test_a_numpy_fitter_and_resampler_drive_the_smc_filter():
    fitter, resampler = SingleBingham(), Multinomial()
    particles = 20000
    f = bmm.SmcFilter(particles=particles, seed=4, fitter=fitter, resampler=resampler)
    maps = run(f)
    assert len(fitter.seen) == len(VIEWS) == len(resampler.seen)
    for samples, weights, _ in fitter.seen:
        assert samples.shape[1] == 4 and np.allclose(np.linalg.norm(samples, axis=1), 1, atol=1e-12)
        assert weights.sum() == particles and np.all(weights >= 1) and np.all(weights == np.round(weights))
    assert len({seed for _, _, seed in fitter.seen}) == len(VIEWS)  # a fresh seed per step
    # The reported effective sample size is that of the log-weights the resampler received.
    w = np.exp(resampler.seen[-1] - resampler.seen[-1].max())
    assert f.last_summary.effective_sample_size == pytest.approx(w.sum() ** 2 / (w ** 2).sum(), rel=1e-9)
    # The posterior is what the fitter returned: the ML Bingham of the last resampled set.
    samples, weights, _ = fitter.seen[-1]
    expected = bmm.fit_bingham(samples, weights)
    Q = bmm.Bingham([-5, -5, -5], np.eye(4)).sample(200, seed=9)
    np.testing.assert_array_equal(f.posterior.components[0].kappa, expected.kappa)
    np.testing.assert_array_equal(f.posterior.components[0].V, expected.V)
    np.testing.assert_allclose(f.posterior.log_density(Q), expected.log_density(Q), rtol=1e-13)
    assert len(f.posterior) == 1 and angle_deg(maps[-1], [1, 0, 0, 0]) < 5


class TooMany:
    def reduce(self, mixture, n_max):
        return mixture


class BadCounts:
    def resample(self, particles, log_weights, seed):
        c = np.zeros(len(log_weights), dtype=np.int64)
        c[0] = len(log_weights) - 1
        return c


class NotUnit:
    def sample(self, posterior, n, seed):
        return np.full((n, 4), 0.6)


class NotAMixture:
    def fit(self, samples, weights, seed):
        return [1.0]


class Boom:
    """Fails from the second call on."""

    def __init__(self):
        self.calls = 0

    def reduce(self, mixture, n_max):
        self.calls += 1
        if self.calls > 1:
            raise RuntimeError("boom from Python")
        return mixture


def test_bad_stage_output_is_refused_and_the_filter_keeps_its_state():
    ms = measurements()
    f = bmm.MultiplyReduceFilter(n_max=2, reducer=TooMany())
    f.step(ms[0])  # 2 components: within n_max
    before = f.posterior.weights
    with pytest.raises(ValueError, match=r"TooMany.reduce\(\) returned 4 components; expected 1 to 2 \(n_max\)"):
        f.step(ms[1])
    assert f.steps == 1 and np.array_equal(f.posterior.weights, before)

    f = bmm.MultiplyReduceFilter(n_max=2, reducer=Boom())
    f.step(ms[0])
    with pytest.raises(RuntimeError, match="boom from Python"):
        f.step(ms[1])
    assert f.steps == 1

    f = bmm.SmcFilter(particles=1000, resampler=BadCounts())
    with pytest.raises(ValueError, match=r"BadCounts.resample\(\): the counts sum to 999; expected 1000"):
        f.step(ms[0])
    assert f.steps == 0
    with pytest.raises(ValueError, match=r"NotUnit.sample\(\) result: row 0 has norm 1.2"):
        bmm.SmcFilter(particles=1000, sampler=NotUnit())
    f = bmm.SmcFilter(particles=1000, fitter=NotAMixture())
    with pytest.raises(ValueError, match=r"NotAMixture.fit\(\) returned list; expected a bmm.BinghamMixture"):
        f.step(ms[0])
    with pytest.raises(TypeError, match="reducer: object has no method reduce"):
        bmm.MultiplyReduceFilter(reducer=object())
    with pytest.raises(ValueError, match="max_components = 0"):
        bmm.SmcFilter(fitter=type("F", (), {"max_components": 0, "fit": lambda self, q, w, s: None})())


def test_the_builtin_pruning_keeps_what_the_python_pruning_keeps():
    ms = measurements()
    builtin, python = bmm.MultiplyReduceFilter(n_max=3, reduction="pruning"), bmm.MultiplyReduceFilter(
        n_max=3, reducer=Pruning())
    for m in ms:
        builtin.step(m)
        python.step(m)
        np.testing.assert_allclose(np.sort(builtin.posterior.weights), np.sort(python.posterior.weights), rtol=1e-12)
    assert not np.array_equal(run(bmm.MultiplyReduceFilter(n_max=3, exact_product_weights=False)),
                              run(bmm.MultiplyReduceFilter(n_max=3)))


@pytest.mark.parametrize("options", [dict(resampling="residual"), dict(resampling="multinomial"),
                                     dict(resampling="stratified"), dict(fit="em"), dict(sampling="mh")])
def test_the_builtin_stage_methods_take_effect(options):
    default = run(bmm.SmcFilter(particles=20000, seed=3))
    maps = run(bmm.SmcFilter(particles=20000, seed=3, **options))
    assert not np.array_equal(maps, default)
    assert angle_deg(maps[-1], [1, 0, 0, 0]) < 5


def test_unknown_stage_methods_are_refused():
    for options, words in [(dict(resampling="best"), "resampling: 'best' is not one of systematic"),
                           (dict(fit="kmeans"), "fit: 'kmeans' is not one of sample_consensus, em"),
                           (dict(sampling="gibbs"), "sampling: 'gibbs' is not one of exact, mh")]:
        with pytest.raises(ValueError, match=words):
            bmm.SmcFilter(**options)
    with pytest.raises(ValueError, match="reduction: 'west' is not one of runnalls, pruning"):
        bmm.MultiplyReduceFilter(reduction="west")
