"""Base class of the transformers that learn nothing: fit is a no-op, transform needs no fit."""
from sklearn.base import BaseEstimator, TransformerMixin


class StatelessTransformer(TransformerMixin, BaseEstimator):
    """A scikit-learn transformer with the ``requires_fit=False`` tag; subclasses implement transform."""

    def fit(self, X, y=None):
        return self

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.requires_fit = False
        return tags
