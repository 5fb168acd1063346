"""System identification: a continuous-time structured prediction-error method.

``identify(t, u, y)`` fits the paper's Table I companion form (or a free canonical
model) to one sampled record, like MATLAB's ``ssest``/``pem``. Pure numerics on 1-D
arrays; reading logs is the job of :mod:`atbmw_tool.io`.
"""

from .diagnostics import (ResidualTests, compare, information_criteria, nrmse_fit, residual_tests,
                          simulate_pd_loop)
from .excitation import chirp, prbs, synthetic_record
from .init import arx, d2c, subspace
from .pem import IdentResult, identify
from .structures import Structure, companion, free, make_structure

__all__ = ["identify", "IdentResult", "compare", "nrmse_fit", "residual_tests", "ResidualTests",
           "information_criteria", "simulate_pd_loop", "prbs", "chirp", "synthetic_record",
           "arx", "subspace", "d2c", "Structure", "companion", "free", "make_structure"]
