"""First- and total-order Sobol' indices with their bootstrap intervals: SALib's
estimators, bit for bit, computed once where SALib computes them per input.

SALib's ``sobol.analyze`` (without second order) estimates, for each input ``j``, S1 by
Saltelli et al. (2010) and ST by Jansen (1999), both divided by the variance of the
pooled ``A`` and ``B`` outputs, and their 95 % intervals from ``num_resamples`` bootstrap
resamples of the N rows.  For each of the D inputs it gathers the resampled ``A`` and
``B`` again, pools them again and takes their range and variance again (three times per
input), although none of that depends on the input: at N = 2048 and 31 inputs it spends
1.5 s an output, 24 times what the estimators themselves cost.  :func:`first_and_total`
does the same arithmetic on the same arrays in the same order, with what does not
depend on the input computed once per output and the resample rows drawn once per
analysis, so its results are SALib's to the last bit (``tests/test_global.py`` compares
them).

One difference is deliberate: SALib seeds its bootstrap only when ``seed`` is truthy,
so ``seed=0`` gave a different interval on every fresh run (the results store then
kept whichever came first).  Here every integer seed, 0 included, is a seed.
"""

from __future__ import annotations

import numpy as np

#: SALib's threshold below which a variance or a range counts as zero.
_EPS = np.finfo(float).eps


def _ratio(num: np.ndarray, var: np.ndarray) -> np.ndarray:
    """``num / var``, 0 where the variance is (numerically) zero, as SALib divides."""
    return np.divide(num, var, out=np.zeros_like(var, dtype=np.float64), where=var > _EPS)


def first_and_total(Y: np.ndarray, num_vars: int, *, num_resamples: int,
                    conf_level: float, seed: int) -> dict[str, np.ndarray]:
    """S1, S1_conf, ST and ST_conf, each (outputs, num_vars), of the outputs ``Y``
    (rows, outputs) of a Saltelli/Sobol' design without second order (SALib's row order:
    ``A``, the D ``AB`` rows, ``B``, per base row)."""
    Y = np.asarray(Y, dtype=float)
    if Y.ndim != 2:
        raise ValueError(f"outputs must be (rows, outputs), got shape {Y.shape}")
    step = num_vars + 2
    if Y.shape[0] % step:
        raise ValueError(f"{Y.shape[0]} rows is not a multiple of {step} (inputs + 2): "
                         "not a Sobol' design without second order")
    if not 0 < conf_level < 1:
        raise ValueError(f"conf_level must be between 0 and 1, got {conf_level}")
    n = Y.shape[0] // step
    resample = np.random.default_rng(seed).integers(n, size=(n, num_resamples))
    # scipy.stats here, not at the top: it is a second of start-up (mostly parsing its
    # distributions' docstrings) for every process that imports jawlab.experiments.
    from scipy.stats import norm

    z = norm.ppf(0.5 + conf_level / 2)
    out = {k: np.zeros((Y.shape[1], num_vars)) for k in ("S1", "S1_conf", "ST", "ST_conf")}
    for o in range(Y.shape[1]):
        y = Y[:, o]
        y = (y - y.mean()) / y.std()  # SALib's normalisation
        a, b = y[0::step], y[step - 1::step]
        var = np.var(np.r_[a, b], axis=0)
        a_r, b_r = a[resample], b[resample]
        pooled_r = np.r_[a_r, b_r]
        var_r = np.var(pooled_r, axis=0)
        # SALib returns zeros for a resample whose pooled range is below eps, and a zero
        # interval where it is exactly zero: either way the interval is 0.
        spread = np.ptp(pooled_r) > _EPS
        for j in range(num_vars):
            ab = y[j + 1::step]
            ab_r = ab[resample]
            out["S1"][o, j] = _ratio(np.mean(b * (ab - a), axis=0), var)
            out["ST"][o, j] = _ratio(0.5 * np.mean((a - ab) ** 2, axis=0), var)
            if spread:
                s1_r = _ratio(np.mean(b_r * (ab_r - a_r), axis=0), var_r)
                st_r = _ratio(0.5 * np.mean((a_r - ab_r) ** 2, axis=0), var_r)
                out["S1_conf"][o, j] = z * s1_r.std(ddof=1)
                out["ST_conf"][o, j] = z * st_r.std(ddof=1)
    return out
