"""Weighted geometric mean of two classifiers' probabilities: the DG classifier's final scores (full-gesture and
online model) and an enrolled full-gesture model's blend with its base; and the sharpening of a full-gesture
model's scores (`proba_power`)."""
import numpy as np

PROBA_FLOOR = 1e-6  # probabilities are clipped to this before their logarithm


def geometric_blend(p, q, q_weight: float) -> np.ndarray:
    """exp((1 - w) log p + w log q), renormalised over the last axis (one vector or a row per sample)."""
    logp = (1.0 - q_weight) * np.log(np.clip(np.asarray(p, dtype=np.float64), PROBA_FLOOR, 1.0)) \
        + q_weight * np.log(np.clip(np.asarray(q, dtype=np.float64), PROBA_FLOOR, 1.0))
    out = np.exp(logp - logp.max(axis=-1, keepdims=True))
    return out / out.sum(axis=-1, keepdims=True)


def sharpen(p, power: float) -> np.ndarray:
    """``p ** power``, renormalised over the last axis (power > 1 sharpens, the class order is kept)."""
    q = np.asarray(p, dtype=np.float64) ** power
    return q / q.sum(axis=-1, keepdims=True)
