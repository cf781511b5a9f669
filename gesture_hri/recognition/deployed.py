"""Runtime API for the online-recognition nodes: the deployed SG / online DG / full DG models."""
import json
from pathlib import Path

import numpy as np

from gesture_hri import channels
from gesture_hri.data.uc2017 import DG_CLASS_NAMES, NON_GESTURE, SG_CLASS_NAMES
from gesture_hri.recognition.persistence import ModelFormatError, load_model

ROLES = ("sg", "dg_online", "dg_full")
STATIC_ROLES, DYNAMIC_ROLES = ("sg",), ("dg_online", "dg_full")
INDEX_FILE = "deployed.json"  # role -> model sub-directory, written by `gesture-hri train`
LEAD_CROP_MIN_FRAMES = 40  # a crop of a gesture that `classify_full` scores keeps at least this many frames


class DeployedModels:
    """The deployed models behind frame-level calls (all return class probabilities); a role that was
    not loaded (see :func:`load_deployed`) is None, its class names empty."""

    def __init__(self, sg, dg_online, dg_full, metadata: dict):
        self.sg, self.dg_online, self.dg_full = sg, dg_online, dg_full
        self.metadata = metadata
        self.static_class_names = tuple(metadata["sg"]["class_names"]) if "sg" in metadata else ()
        self.dynamic_class_names = tuple(metadata["dg_online"]["class_names"]) if "dg_online" in metadata else ()
        self.synthetic_dynamic = bool(metadata.get("dg_online", {}).get("synthetic", False))

    def classify_static(self, frame28) -> np.ndarray:
        """Probabilities over the SG classes for one frame (28,)."""
        return self.sg.predict_proba(np.asarray(frame28, dtype=np.float64)[None, :])[0]

    def dynamic_start(self):
        """State of a new dynamic gesture for `dynamic_step`."""
        return self.dg_online.start()

    def dynamic_step(self, state, frame28) -> np.ndarray:
        """Add one frame to the gesture in ``state``; probabilities over the DG classes so far."""
        return self.dg_online.step(state, frame28)

    def classify_full(self, sample, lead_crops=(0,)) -> np.ndarray:
        """Probabilities over the DG classes for a complete gesture (n, 28): their mean over the crops that leave
        out the first ``lead_crops`` frames, those that keep at least ``LEAD_CROP_MIN_FRAMES`` (the whole sample
        when none does)."""
        sample = np.asarray(sample, dtype=np.float64)
        crops = [sample[k:] for k in lead_crops if len(sample) - k >= LEAD_CROP_MIN_FRAMES] or [sample]
        return self.dg_full.predict_proba(crops).mean(axis=0)

    def warm_up(self, lead_crops=(0,)) -> None:
        """One call of each loaded model on a neutral hand (no state kept): the first call of a network pays its
        lazy set-up (26 ms instead of 5 for a network), and a forest's first call builds its `CompiledForest`,
        which must not delay the first live decision."""
        frame = np.zeros(channels.N_CHANNELS)
        frame[channels.GLOVE] = np.mean(channels.GLOVE_RANGE)  # position and angles at the origin
        if self.sg is not None:
            self.classify_static(frame)
        if self.dg_online is not None:
            self.dynamic_step(self.dynamic_start(), frame)
        if self.dg_full is not None:
            self.classify_full(np.repeat(frame[None, :], LEAD_CROP_MIN_FRAMES + max(lead_crops), axis=0), lead_crops)


def load_deployed(models_dir, roles=ROLES) -> DeployedModels:
    """Load the models of ``roles`` written by `gesture-hri train` (see docs/recognition.md).

    A node loads only what it serves (the SG classifier ``STATIC_ROLES``, the DG classifier
    ``DYNAMIC_ROLES``): each model's imports and memory are its own.

    Raises ModelFormatError naming the file on a missing or corrupt file, a model of
    the wrong kind for its role, class names that do not match the estimator or are no
    labels of its kind (SG1..SG24; DG1..DG10, NG), or online and full DG models with
    different classes.
    """
    unknown = [r for r in roles if r not in ROLES]
    if unknown or not roles:
        raise ValueError(f"roles {list(roles)}: expected some of {list(ROLES)}")
    models_dir = Path(models_dir)
    index_path = models_dir / INDEX_FILE
    try:
        index = json.loads(index_path.read_text())
    except FileNotFoundError:
        raise ModelFormatError(f"{index_path}: missing; run `gesture-hri train --out {models_dir}`") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ModelFormatError(f"{index_path}: corrupt ({exc})") from None
    models, metadata = {}, {}
    expected = {"sg": ("static", False), "dg_online": ("dynamic", True), "dg_full": ("dynamic", False)}
    for role in roles:
        if not isinstance(index, dict) or not isinstance(index.get(role), str):
            raise ModelFormatError(f"{index_path}: no entry for role '{role}'")
        model, meta = load_model(models_dir / index[role])
        kind, online = expected[role]
        if model.input_kind != kind or (online and not model.online):
            raise ModelFormatError(f"{models_dir / index[role]}: a {type(model).__name__} cannot serve as '{role}'")
        if "class_names" not in meta:
            raise ModelFormatError(f"{models_dir / index[role]}: metadata has no class_names")
        known = SG_CLASS_NAMES if kind == "static" else (*DG_CLASS_NAMES, NON_GESTURE)
        strange = [name for name in meta["class_names"] if name not in known]
        if strange:  # the decision stage would drop every such label (unknown_label): no command from them
            raise ModelFormatError(f"{models_dir / index[role]}: class names {strange[:5]} are not {kind} gesture "
                                   f"labels ({known[0]}..{known[-1]})")
        models[role], metadata[role] = model, meta
    online_names, full_names = (metadata.get(r, {}).get("class_names") for r in ("dg_online", "dg_full"))
    if online_names is not None and full_names is not None and online_names != full_names:
        raise ModelFormatError(f"{models_dir}: the online and full DG models have different classes "
                               f"({online_names} vs {full_names}); train them together")
    return DeployedModels(models.get("sg"), models.get("dg_online"), models.get("dg_full"), metadata)
