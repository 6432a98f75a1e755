"""bmm: Bingham mixture models for multi-view orientation estimation (the C++ engine from numpy).

Quaternions are (w, x, y, z), Hamilton, rows of float arrays: a single one has shape (4,), many
shape (N, 4). Every function that loops runs in C++ (TBB-parallel where it says so) with the GIL
released; bad input raises ValueError with the C++ library's message.
"""
from ._core import (  # noqa: F401
    Bingham,
    BinghamMixture,
    GaussianMeasurementModel,
    MapEstimate,
    MultiplyReduceFilter,
    SmcFilter,
    StepSummary,
    SymmetricMeasurementModel,
    ViewClassificationModel,
    check_symmetry_group,
    default_symmetric_alpha,
    fit_bingham,
    gaussian_noise,
    kl_divergence,
    log_normalizer,
    log_normalizer_derivatives,
    multiply,
    reduce_runnalls,
    symmetry_group,
    MIN_CONCENTRATION,
    __version__,
)
from ._fuse import FuseError, FuseResult, fuse  # noqa: F401
