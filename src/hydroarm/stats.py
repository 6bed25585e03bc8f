"""Summary statistics of sweep results: mean, standard deviation, Student-t 95 % CI."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from scipy import stats as _st


@dataclasses.dataclass(frozen=True)
class Summary:
    """Statistics of one sample (units those of the metric).

    Attributes:
        n: sample size (finite values only).
        mean: sample mean.
        std: sample standard deviation (ddof = 1; NaN if n < 2).
        ci_low: lower end of the two-sided confidence interval of the mean.
        ci_high: upper end.
        level: confidence level (0.95).
    """

    n: int
    mean: float
    std: float
    ci_low: float
    ci_high: float
    level: float = 0.95

    @property
    def half_width(self) -> float:
        """Half-width of the confidence interval."""
        return 0.5 * (self.ci_high - self.ci_low)


def t_quantile(p: float, dof: int) -> float:
    """The p-quantile of Student's t with ``dof`` degrees of freedom."""
    return float(_st.t.ppf(p, dof))


def summarize(values: Sequence[float], level: float = 0.95) -> Summary:
    """Mean, std and the Student-t confidence interval mean ± t_{(1+level)/2, n−1} s/√n.

    Non-finite values are left out. With n < 2 the std and the interval are NaN
    (the interval collapses to the mean for n = 1 only if the std is known, which
    it is not).
    """
    x = np.asarray([v for v in values if v is not None], dtype=float)
    x = x[np.isfinite(x)]
    n = int(x.size)
    if n == 0:
        nan = math.nan
        return Summary(0, nan, nan, nan, nan, level)
    mean = float(x.mean())
    if n < 2:
        return Summary(1, mean, math.nan, math.nan, math.nan, level)
    std = float(x.std(ddof=1))
    half = t_quantile(0.5 + 0.5 * level, n - 1) * std / math.sqrt(n)
    return Summary(n, mean, std, mean - half, mean + half, level)
