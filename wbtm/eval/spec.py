"""The evaluation spec: what ``wbtm-eval`` runs and how it scores (the schema of ``conf/eval``).

The thresholds the paper fixes are constants, not settings: segment IoU > 0.4
(:data:`wbtm.eval.metrics.SEGMENT_IOU`), a returned forgotten segment more than 50% the
forgotten action (:data:`~wbtm.eval.metrics.FORGOTTEN_FRACTION`), box IoU > 0.4
(:data:`~wbtm.eval.metrics.BOX_IOU`), the top three tuples
(:data:`wbtm.inference.patching.TOP_TUPLES`) and 20% windows
(:data:`~wbtm.inference.patching.WINDOW_FRACTION`). This module holds settings only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from wbtm.eval.metrics import FRAME_RULES
from wbtm.inference.locate import LocateSpec

__all__ = ["EvalSpec", "METHODS", "THRESHOLD_VIDEOS", "validate_eval_spec"]

METHODS = ("hmm", "lda", "catm", "wbtm")
THRESHOLD_VIDEOS = ("forgotten", "all")


@dataclass(frozen=True)
class EvalSpec:
    """Settings of the evaluation protocol.

    Attributes
    ----------
    methods : tuple of str
        Which of ``hmm``, ``lda``, ``catm``, ``wbtm`` to train and score, in table order.
    seeds : tuple of int
        One training run per seed, per method and scene; results report mean and std.
    frame_rule : {"start", "centre", "majority"}
        How clip topics become frame topics (:func:`wbtm.eval.metrics.frame_predictions`); also
        which frames a retrieved segment covers ("majority" uses "start" there). Default
        "centre": a clip describes the frames around its centre, which is also the timestamp
        ``wbtm.features`` gives it ("start" would shift every topic by half a clip, 10 frames).
    threshold_videos : {"forgotten", "all"}
        Training videos the forget_score threshold is chosen on: those with a forgotten action
        (the paper; docs/design.md, *Threshold and calibration*) or every training video.
    include_video_ends : bool
        Also try inserting the forgotten action before the first / after the last segment.
    min_run_clips : int
        The detector first merges runs of fewer clips into a neighbour
        (:func:`wbtm.inference.patching.smooth_runs`); 1 (the paper): never. Segmentation
        scores always use the raw assignments.
    n_action_topics_sweep : tuple of int
        Numbers of action-topics for the metric-vs-K plots (the paper's Figs. 6-7); empty: no
        sweep (each method uses its configured number).
    n_pictures : int
        Detection pictures per scene and method (query's last frame with the box beside frames
        of the retrieved segment); needs colour frames.
    write_predictions : bool
        Write ``predictions/<scene>/<video>.npz``.
    locate : LocateSpec
        Object localisation in the query's last frame.
    """

    methods: tuple[str, ...] = METHODS
    seeds: tuple[int, ...] = (0, 1, 2)
    frame_rule: str = "centre"
    threshold_videos: str = "forgotten"
    include_video_ends: bool = False
    min_run_clips: int = 1
    n_action_topics_sweep: tuple[int, ...] = ()
    n_pictures: int = 3
    write_predictions: bool = True
    locate: LocateSpec = field(default_factory=LocateSpec)

    def __post_init__(self) -> None:
        # OmegaConf.to_object gives lists for tuple fields: keep the spec hashable.
        for name in ("methods", "seeds", "n_action_topics_sweep"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        validate_eval_spec(self)


def validate_eval_spec(spec: EvalSpec) -> None:
    """Raise ValueError naming the ``eval.*`` key that is out of range."""
    bad = [m for m in spec.methods if m not in METHODS]
    if bad or not spec.methods:
        raise ValueError(f"eval.methods: expected a non-empty subset of {METHODS}, found "
                         f"{list(spec.methods)}")
    if len(set(spec.methods)) != len(spec.methods):
        raise ValueError(f"eval.methods: duplicates in {list(spec.methods)}")
    if not spec.seeds or len(set(spec.seeds)) != len(spec.seeds):
        raise ValueError(f"eval.seeds: expected distinct seeds, found {list(spec.seeds)}")
    if spec.frame_rule not in FRAME_RULES:
        raise ValueError(f"eval.frame_rule: expected one of {FRAME_RULES}, found "
                         f"{spec.frame_rule!r}")
    if spec.threshold_videos not in THRESHOLD_VIDEOS:
        raise ValueError(f"eval.threshold_videos: expected one of {THRESHOLD_VIDEOS}, found "
                         f"{spec.threshold_videos!r}")
    if any(k < 2 for k in spec.n_action_topics_sweep):
        raise ValueError(f"eval.n_action_topics_sweep: expected values >= 2, found "
                         f"{list(spec.n_action_topics_sweep)}")
    if spec.min_run_clips < 1:
        raise ValueError(f"eval.min_run_clips: expected >= 1, found {spec.min_run_clips}")
    if spec.n_pictures < 0:
        raise ValueError(f"eval.n_pictures: expected >= 0, found {spec.n_pictures}")
