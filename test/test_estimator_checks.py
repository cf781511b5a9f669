"""scikit-learn's estimator checks (``check_estimator``) on every transformer and gesture model we define.

NoisyMLPClassifier takes (n_samples, n_features) arrays and passes every check. The
others take inputs the checks' generated data cannot be: a list of variable-length
(n_i, d) gesture samples (the dynamic-gesture transformers and models), or (n, 28)
fused frames in the fixed channel layout of gesture_hri.channels (the static ones).
Those data checks are listed below as expected failures, each with its reason; the
API checks (mixin order, parameters stored by ``__init__``, get/set_params, clone,
repr, tags) must pass for all. Strict both ways: a check that fails unexpectedly,
or an expected failure that passes (stale list), fails the test. Only the checks in
ENVIRONMENT_SKIPS may skip (sklearn skips them for a missing optional dependency).
Tiny configurations keep each estimator to seconds.
"""
import pytest
import torch
from sklearn.utils.estimator_checks import check_estimator

from gesture_hri.recognition.cubic_resample import CubicResample
from gesture_hri.recognition.full_models import FullGestureClassifier
from gesture_hri.recognition.local_frame import LocalFrame
from gesture_hri.recognition.online_pv import PVOnlineClassifier
from gesture_hri.recognition.online_rocket import RocketOnlineClassifier
from gesture_hri.recognition.online_sequence import SequenceNetClassifier
from gesture_hri.recognition.principal_vector import PrincipalVectorFeatures
from gesture_hri.recognition.sequence_scaler import ChannelScaler
from gesture_hri.recognition.static_features import StaticFeatures, UserGloveCalibration
from gesture_hri.recognition.static_models import StaticGestureClassifier
from gesture_hri.recognition.torch_nets import NoisyMLPClassifier

torch.set_num_threads(1)

SEQUENCES = "takes a list of variable-length (n_i, d) gesture samples, not one (n_samples, n_features) array"
FRAMES = "takes (n, 28) fused frames in the fixed channel layout of gesture_hri.channels"
ENVIRONMENT_SKIPS = {"check_array_api_input", "check_classifier_data_not_an_array"}  # SCIPY_ARRAY_API, pandas
MUST_PASS = {"check_mixin_order", "check_no_attributes_set_in_init", "check_parameters_default_constructible",
             "check_get_params_invariance", "check_set_params", "check_estimator_repr", "check_estimator_cloneable",
             "check_do_not_raise_errors_in_init_or_set_params", "check_valid_tag_types"}


def checks(names: str) -> set[str]:
    return {f"check_{name}" for name in names.split()}


STATELESS_SEQUENCE = checks("""
    complex_data dict_unchanged dtype_object estimator_sparse_tag estimators_dtypes
    estimators_empty_data_messages estimators_nan_inf estimators_pickle f_contiguous_array_estimator fit1d
    fit2d_predict1d fit_idempotent fit_score_takes_y methods_sample_order_invariance methods_subset_invariance
    n_features_in n_features_in_after_fitting pipeline_consistency transformer_data_not_an_array
    transformer_general transformer_preserve_dtypes transformers_unfitted_stateless
""")
CHANNEL_SCALER = checks("""
    complex_data estimator_sparse_array estimator_sparse_matrix estimator_sparse_tag
    estimators_empty_data_messages estimators_nan_inf fit2d_predict1d n_features_in n_features_in_after_fitting
    transformer_data_not_an_array transformer_general transformer_preserve_dtypes
""")
STATIC_FEATURES = checks("""
    complex_data dict_unchanged dont_overwrite_parameters dtype_object estimator_sparse_array
    estimator_sparse_matrix estimator_sparse_tag estimators_dtypes estimators_empty_data_messages
    estimators_fit_returns_self estimators_nan_inf estimators_overwrite_params estimators_pickle
    f_contiguous_array_estimator fit2d_1feature fit2d_1sample fit2d_predict1d fit_check_is_fitted fit_idempotent
    fit_score_takes_y methods_sample_order_invariance methods_subset_invariance n_features_in
    n_features_in_after_fitting pipeline_consistency positive_only_tag_during_fit readonly_memmap_input
    transformer_data_not_an_array transformer_general transformer_preserve_dtypes
""")
USER_CALIBRATION = checks("""
    complex_data estimator_sparse_array estimator_sparse_matrix estimator_sparse_tag
    estimators_empty_data_messages estimators_nan_inf fit1d fit2d_1sample fit2d_predict1d n_features_in
    n_features_in_after_fitting transformer_general
""")
GESTURE_MODEL = checks("""
    classifier_data_not_an_array classifiers_classes classifiers_one_label classifiers_regression_target
    classifiers_train complex_data dict_unchanged dont_overwrite_parameters dtype_object estimator_sparse_array
    estimator_sparse_matrix estimator_sparse_tag estimators_dtypes estimators_empty_data_messages
    estimators_fit_returns_self estimators_nan_inf estimators_overwrite_params estimators_pickle
    f_contiguous_array_estimator fit2d_1feature fit2d_1sample fit2d_predict1d fit_check_is_fitted fit_idempotent
    fit_score_takes_y methods_sample_order_invariance methods_subset_invariance n_features_in
    n_features_in_after_fitting pipeline_consistency positive_only_tag_during_fit readonly_memmap_input
    requires_y_none supervised_y_2d
""")


ESTIMATORS = {
    "NoisyMLPClassifier": (lambda: NoisyMLPClassifier(hidden=(16,), noise_std=0.1, lr=1e-2, max_epochs=10,
                                                      patience=0), set(), None),
    "CubicResample": (lambda: CubicResample(n_knots=5), STATELESS_SEQUENCE, SEQUENCES),
    "LocalFrame": (LocalFrame, STATELESS_SEQUENCE, SEQUENCES),
    "PrincipalVectorFeatures": (PrincipalVectorFeatures, STATELESS_SEQUENCE, SEQUENCES),
    "ChannelScaler": (ChannelScaler, CHANNEL_SCALER, SEQUENCES),
    "StaticFeatures": (StaticFeatures, STATIC_FEATURES, FRAMES),
    "UserGloveCalibration": (UserGloveCalibration, USER_CALIBRATION, FRAMES),
    "StaticGestureClassifier": (lambda: StaticGestureClassifier("nb"), GESTURE_MODEL, FRAMES),
    "FullGestureClassifier": (lambda: FullGestureClassifier("ci", "lr", n_knots=5), GESTURE_MODEL, SEQUENCES),
    "PVOnlineClassifier": (lambda: PVOnlineClassifier("knn"), GESTURE_MODEL, SEQUENCES),
    "RocketOnlineClassifier": (lambda: RocketOnlineClassifier(kernels_per_dilation=2, n_biases=1), GESTURE_MODEL,
                               SEQUENCES),
    "SequenceNetClassifier": (lambda: SequenceNetClassifier(dense=4, hidden=4, epochs=1), GESTURE_MODEL, SEQUENCES),
}


@pytest.mark.parametrize("name", list(ESTIMATORS))
def test_sklearn_estimator_checks(name):
    make, expected, reason = ESTIMATORS[name]
    results = check_estimator(make(), expected_failed_checks={check: reason for check in expected},
                              on_fail=None, on_skip=None)
    by_status = {}
    for r in results:
        by_status.setdefault(r["status"], {})[r["check_name"]] = r["exception"]
    failed = by_status.get("failed", {})
    assert not failed, "\n".join(f"{check}: {str(exc)[:300]}" for check, exc in failed.items())
    assert set(by_status.get("xfail", {})) == expected, "expected failures that now pass: update the list"
    assert set(by_status.get("skipped", {})) <= ENVIRONMENT_SKIPS
    assert MUST_PASS <= set(by_status["passed"])
