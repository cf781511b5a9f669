"""The full-gesture models' fast path (`fast_pipeline.pipeline_proba`) gives scikit-learn's probabilities."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gesture_hri.data.synthetic import generate_dynamic
from gesture_hri.recognition.fast_pipeline import pipeline_proba
from gesture_hri.recognition.full_models import FullGestureClassifier
from gesture_hri.recognition.motion_frame import set_user_rotation


@pytest.fixture(scope="module")
def dynamic(static_set):
    return generate_dynamic(n_subjects=2, reps_per_class=3, seed=2, static_set=static_set)


def _crops(dynamic):
    sample = dynamic.samples[0]
    return [sample[k:] for k in (0, 5, 10)] + list(dynamic.samples[1:4])


@pytest.mark.parametrize("features,method", [("ci", "ann+lr"), ("ci", "lr"), ("ci", "ann"), ("pv", "ann+lr")])
def test_fast_path_equals_scikit_learn(dynamic, features, method):
    model = FullGestureClassifier(features, method, n_knots=12).fit(dynamic.samples, dynamic.labels)
    crops = _crops(dynamic)
    fast = pipeline_proba(model.pipeline_, crops)
    assert fast is not None and fast.shape == (len(crops), len(model.classes_))
    np.testing.assert_allclose(fast, model.pipeline_.predict_proba(crops), rtol=0, atol=1e-9)
    np.testing.assert_allclose(model.predict_proba(crops), fast, rtol=0, atol=0)
    set_user_rotation(model, Rotation.from_rotvec([0.0, 0.0, 0.6]).as_matrix())  # enrolment's motion frame
    np.testing.assert_allclose(pipeline_proba(model.pipeline_, crops), model.pipeline_.predict_proba(crops),
                               rtol=0, atol=1e-9)


def test_other_heads_and_bad_samples_take_scikit_learn_s_path(dynamic):
    model = FullGestureClassifier("ci", "lda", n_knots=12).fit(dynamic.samples, dynamic.labels)
    crops = _crops(dynamic)
    assert pipeline_proba(model.pipeline_, crops) is None
    np.testing.assert_array_equal(model.predict_proba(crops), model.pipeline_.predict_proba(crops))
    lr = FullGestureClassifier("ci", "lr", n_knots=12).fit(dynamic.samples, dynamic.labels)
    bad = crops[0].copy()
    bad[3, 7] = np.nan
    assert pipeline_proba(lr.pipeline_, [bad]) is None
    with pytest.raises(ValueError, match="finite"):
        lr.predict_proba([bad])
