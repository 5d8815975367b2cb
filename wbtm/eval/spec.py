"""The evaluation spec: what ``wbtm-eval`` runs (the schema of ``conf/eval``).

How detection runs is :class:`wbtm.detection.spec.DetectSpec` (``conf/detect``), shared with
the watcher. The thresholds the paper fixes are constants, not settings: segment IoU > 0.4
(:data:`wbtm.eval.metrics.SEGMENT_IOU`), a returned forgotten segment more than 50% the
forgotten action (:data:`wbtm.detection.calibration.FORGOTTEN_FRACTION`), box IoU > 0.4
(:data:`~wbtm.eval.metrics.BOX_IOU`) and 20% windows
(:data:`wbtm.detection.score.WINDOW_FRACTION`). This module holds settings only.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["EvalSpec", "METHODS", "ORACLES", "validate_eval_spec"]

METHODS = ("hmm", "lda", "catm", "wbtm")
ORACLES = ("none", "labels", "supervised")


@dataclass(frozen=True)
class EvalSpec:
    """Settings of the evaluation protocol.

    Attributes
    ----------
    methods : tuple of str
        Which of ``hmm``, ``lda``, ``catm``, ``wbtm`` to train and score, in table order.
    seeds : tuple of int
        One training run per seed, per method and scene; results report mean and std.
    redraw_dictionaries : bool
        Seed s also fits its own human and object dictionaries (k-means seeded with
        ``features.seed + s``), so that the spread over seeds holds the dictionary's draw too
        (the default); False: every seed reads the words of one pair of dictionaries
        (``features.seed``). Measured on ``bench``: the draw moves a method's Frame-Acc by as
        much as the sampler's seed does (docs/results.md, *The `bench` preset (test split)*).
    oracle : {"none", "labels", "supervised"}
        ``"labels"``: detection on oracle segments, the query's and the training videos' topics
        taken from the ground-truth classes (topic = class), so that detection is measured
        apart from segmentation; no model is trained (the run is reported as method
        ``oracle``). ``"supervised"``: the same on the segments a supervised HMM decodes from
        the clip words, trained on the training split's labels, words tempered as the topic
        models' (:class:`wbtm.eval.supervised.SupervisedHMM`; method ``supervised``): what detection
        gets from the best segmentation these words allow, the bound for the topic models.
    n_action_topics_sweep : tuple of int
        Numbers of action-topics for the metric-vs-K plots (the paper's Figs. 6-7); empty: no
        sweep (each method uses its configured number).
    n_pictures : int
        Detection pictures per scene and method (query's last frame with the box beside frames
        of the retrieved segment); needs colour frames.
    write_predictions : bool
        Write ``predictions/<scene>/<video>.npz``.
    """

    methods: tuple[str, ...] = METHODS
    seeds: tuple[int, ...] = (0, 1, 2)
    redraw_dictionaries: bool = True
    oracle: str = "none"
    n_action_topics_sweep: tuple[int, ...] = ()
    n_pictures: int = 3
    write_predictions: bool = True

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
    if spec.oracle not in ORACLES:
        raise ValueError(f"eval.oracle: expected one of {ORACLES}, found {spec.oracle!r}")
    if any(k < 2 for k in spec.n_action_topics_sweep):
        raise ValueError(f"eval.n_action_topics_sweep: expected values >= 2, found "
                         f"{list(spec.n_action_topics_sweep)}")
    if spec.n_pictures < 0:
        raise ValueError(f"eval.n_pictures: expected >= 0, found {spec.n_pictures}")
