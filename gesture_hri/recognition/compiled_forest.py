"""Fast evaluation of a fitted scikit-learn tree ensemble (random forest / extra trees).

scikit-learn's ``predict_proba`` costs milliseconds for one sample (thread pool and
validation overhead per call). `CompiledForest` copies the fitted trees into flat
numpy arrays and walks all trees at once, one level per iteration, which gives the
same probabilities in tens of microseconds for a single frame.
"""
import weakref

import numpy as np


class CompiledForest:
    """Flat-array copy of a fitted ``RandomForestClassifier`` / ``ExtraTreesClassifier``.

    ``predict_proba(X)`` equals the forest's ``predict_proba(X)`` (soft vote of the
    trees' leaf class frequencies; inputs compared in float32 as scikit-learn does).
    """

    def __init__(self, forest):
        if not hasattr(forest, "estimators_"):
            raise ValueError("CompiledForest needs a fitted tree ensemble (estimators_ missing)")
        features, thresholds, children, values, roots, depth = [], [], [], [], [], 0
        offset = 0
        for est in forest.estimators_:
            tree = est.tree_
            n = tree.node_count
            leaf = tree.children_left < 0
            left = np.where(leaf, np.arange(n), tree.children_left) + offset
            right = np.where(leaf, np.arange(n), tree.children_right) + offset
            value = tree.value[:, 0, :].astype(np.float64)
            value /= np.maximum(value.sum(axis=1, keepdims=True), 1e-300)
            features.append(np.where(leaf, 0, tree.feature))
            thresholds.append(np.where(leaf, np.inf, tree.threshold))
            children.append(np.stack([left, right], axis=1))
            values.append(value)
            roots.append(offset)
            depth = max(depth, tree.max_depth)
            offset += n
        self.feature_ = np.concatenate(features).astype(np.intp)
        self.threshold_ = np.concatenate(thresholds).astype(np.float32)
        self.children_ = np.concatenate(children).astype(np.intp)
        self.value_ = np.concatenate(values)
        self.roots_ = np.asarray(roots, dtype=np.intp)
        self.depth_ = int(depth)
        self.classes_ = np.asarray(forest.classes_)

    def leaves(self, X) -> np.ndarray:
        """(N, n_trees) flat indices of the leaf each sample reaches in each tree."""
        X = np.asarray(X, dtype=np.float32)
        if X.ndim == 1:
            X = X[None, :]
        rows = np.arange(len(X))[:, None]
        node = np.broadcast_to(self.roots_, (len(X), len(self.roots_))).copy()
        for _ in range(self.depth_):
            go_right = X[rows, self.feature_[node]] > self.threshold_[node]
            node = self.children_[node, go_right.astype(np.intp)]
        return node

    def predict_proba(self, X) -> np.ndarray:
        """(N, K) class probabilities: the mean over trees of the leaf class frequencies."""
        return self.value_[self.leaves(X)].mean(axis=1)

    def predict(self, X) -> np.ndarray:
        return self.classes_[np.argmax(self.predict_proba(X), axis=1)]


_COMPILED: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()  # fitted forest -> its CompiledForest


def compiled_forest(forest) -> CompiledForest:
    """The `CompiledForest` of a fitted forest, built at its first call and kept while the forest lives (nothing
    is added to the forest or its pickle)."""
    compiled = _COMPILED.get(forest)
    if compiled is None:
        compiled = _COMPILED[forest] = CompiledForest(forest)
    return compiled
