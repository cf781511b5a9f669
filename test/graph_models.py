"""Small, fast models of the deployed kinds for integration tests of the recognition graph."""
import numpy as np

from gesture_hri.data.sources import static_data
from gesture_hri.data.synthetic import generate_dynamic
from gesture_hri.recognition.full_models import FullGestureClassifier
from gesture_hri.recognition.online_rocket import RocketOnlineClassifier
from gesture_hri.recognition.static_models import StaticGestureClassifier
from gesture_hri.recognition.training import write_index


def train_small_models(out, unseen_subjects):
    """Train SG (kNN), online DG (small ROCKET) and full DG (LDA) models into ``out``, without
    ``unseen_subjects`` (the stream's, in the static set compose used); return ``out``."""
    static = static_data(log=lambda message: None)
    unseen = list(unseen_subjects)
    assert unseen and np.isin(unseen, static.subjects).all()
    static = static.subset(~np.isin(static.subjects, unseen))
    StaticGestureClassifier(method="knn").fit(static.frames, static.labels).save(
        out / "sg", class_names=static.class_names, role="sg")
    dynamic = generate_dynamic(n_subjects=3, reps_per_class=8, seed=0, static_set=static)
    RocketOnlineClassifier(kernels_per_dilation=6, prefix_stride=10).fit(dynamic.samples, dynamic.labels).save(
        out / "dg_online", class_names=dynamic.class_names, role="dg_online", synthetic=True)
    FullGestureClassifier(features="ci", method="lda").fit(dynamic.samples, dynamic.labels).save(
        out / "dg_full", class_names=dynamic.class_names, role="dg_full", synthetic=True)
    write_index(out)
    return out
