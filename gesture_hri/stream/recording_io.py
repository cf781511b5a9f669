"""Build a :class:`gesture_hri.replay.Recording` (what the driver nodes replay) from a bag or a scenario."""
from gesture_hri.replay import Recording
from gesture_hri.stream.compose import ComposedStream, compose
from gesture_hri.stream.stream_bag import read_stream_bag


def recording_from_stream(stream: ComposedStream, source: str = "") -> Recording:
    """A Recording of a composed (or bag-read) stream; truth as one dict of GroundTruth fields per glove frame."""
    t = stream.truth
    truth = [
        {"phase": int(t.phase[k]), "label": str(t.label[k]), "gesture_index": int(t.gesture_index[k]),
         "completion": float(t.completion[k]), "subject": str(t.subject[k])}
        for k in range(len(t))
    ]
    return Recording(stream.glove_stamps, stream.glove, stream.tracker_stamps, stream.tracker, truth,
                     source or stream.name)


def recording_from_bag(path) -> Recording:
    """A Recording of the /glove/raw, /tracker/pose (and /ground_truth) topics of a bag."""
    return recording_from_stream(read_stream_bag(path), source=f"bag {path}")


def recording_from_scenario(scenario, data_dir=None) -> Recording:
    """A Recording composed from a scenario (file path, shipped name, dict or Scenario)."""
    stream = compose(scenario, data_dir)
    return recording_from_stream(stream, source=f"scenario {stream.name}")
