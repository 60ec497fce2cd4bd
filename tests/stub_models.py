"""A stand-in estimator for tests that need a model whose predictions are known in advance."""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator


class Constant(BaseEstimator):
    """Predicts `value` whatever it was fitted on."""

    def __init__(self, value: float = 0.0):
        self.value = value

    def fit(self, X, y):
        return self

    def predict(self, X):
        return np.full(np.asarray(X).shape[0], self.value)
