"""Everything Algorithm 1 takes from the training split, in one object: the bank of training
segments, the structure of normal videos, the calibrated threshold and time weight, and the
settings. The evaluation and the watcher build it the same way (:meth:`Detector.from_training`)
and call :meth:`Detector.detect` on each query.

Reads no file and no image. Shapes: C clips, K action-topics.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass, replace

import numpy as np

from wbtm.detection.bank import SegmentBank
from wbtm.detection.calibration import (
    Calibration,
    Infer,
    VideoTruth,
    held_out_structures,
    labelled_accuracy,
    labelled_threshold,
    pseudo_calibration,
)
from wbtm.detection.detect import Detection, detect
from wbtm.detection.ranking import Structure, learn_structure
from wbtm.detection.spec import DetectSpec
from wbtm.features.corpus import Corpus, Document
from wbtm.models.base import Assignment, Estimator

__all__ = ["Detector"]


@dataclass(frozen=True, eq=False)
class Detector:
    """Algorithm 1 with what it learned from the training split.

    Attributes
    ----------
    spec : DetectSpec (its ``time_weight`` is the calibrated one)
    bank : SegmentBank
    structure : Structure
    calibration : Calibration
    estimator : the fitted estimator (its Eq. 3 for ``ranking="paper"``), or None (oracle)
    labelled_check : float or None
        FA-Acc at the calibrated threshold on the training videos with a labelled forgotten
        action (the check of a pseudo calibration), where there are any.
    """

    spec: DetectSpec
    bank: SegmentBank
    structure: Structure
    calibration: Calibration
    estimator: Estimator | None = None
    labelled_check: float | None = None

    @classmethod
    def from_training(cls, train: Corpus, assignments: Sequence[Assignment], spec: DetectSpec,
                      infer: Infer, n_topics: int, estimator: Estimator | None = None,
                      n_object_topics: int = 0,
                      truth_of: Callable[[str], VideoTruth] | None = None,
                      mapping: np.ndarray | None = None,
                      calibration: Calibration | None = None,
                      background_topics: Collection[int] = ()) -> Detector:
        """Bank, structure and calibration from the training corpus and its assignments.

        ``infer`` re-infers cut training videos (pseudo calibration); ``truth_of`` gives the
        labelled forgotten actions where the dataset has them (``calibration="labelled"``, and
        the check of a pseudo one); ``calibration`` given: used as it is (a stored one);
        ``background_topics``: topics that are no action (class 0 of ground-truth or supervised
        segments), left out of the bank, so never reminded of nor cut for a pseudo query.
        """
        by_name = {a.name: a for a in assignments}
        docs = train.documents
        assigns = [by_name[d.name] for d in docs]
        bank = SegmentBank.from_corpus(train, assigns, spec.frame_rule, spec.min_run_clips,
                                       background_topics)
        structure = learn_structure(docs, assigns, n_topics, n_object_topics, spec.min_run_clips,
                                    spec.presence_l2)
        truth = truth_of or (lambda name: VideoTruth())
        check, negatives = None, None
        if calibration is None and spec.calibration == "pseudo":
            calibration, negatives = pseudo_calibration(docs, assigns, bank, spec, infer,
                                                        structure, estimator)
        elif calibration is None:
            t = labelled_threshold(docs, assigns, bank, truth, spec, structure, estimator,
                                   mapping)
            if t is None:
                warnings.warn("detection: no training video with a labelled forgotten action "
                              f"(detect.threshold_videos={spec.threshold_videos!r}); the "
                              "threshold is -inf (claim whenever there is a candidate)",
                              RuntimeWarning, stacklevel=2)
            calibration = Calibration(-math.inf if t is None else t, spec.time_weight,
                                      "none" if t is None else "labelled")
        spec = replace(spec, time_weight=calibration.time_weight)
        if truth_of is not None and calibration.rule == "pseudo":
            if negatives is None:  # a stored calibration: its videos ranked as it ranked them
                held = held_out_structures(docs, assigns, structure, spec.calibration_folds,
                                           spec.presence_l2)
                negatives = [detect(d, a, bank, spec, h, estimator, exclude_video=d.name)
                             for d, a, h in zip(docs, assigns, held, strict=True)]
            check = labelled_accuracy(negatives, bank, truth, calibration.threshold)
        return cls(spec, bank, structure, calibration, estimator, check)

    @classmethod
    def for_estimator(cls, estimator: Estimator, train: Corpus, spec: DetectSpec,
                      assignments: Sequence[Assignment] | None = None,
                      truth_of: Callable[[str], VideoTruth] | None = None,
                      mapping: np.ndarray | None = None,
                      calibration: Calibration | None = None) -> Detector:
        """:meth:`from_training` for a fitted estimator: its topics of the training corpus
        (``assignments``, inferred when not given), its re-inference of cut videos, its
        numbers of topics (object-topics only where the corpus has object words)."""
        if assignments is None:
            assignments = estimator.infer(train)
        n_obj = int(getattr(estimator, "n_object_topics", 0) or 0) if train.has_objects else 0

        def infer(docs: Sequence[Document]) -> Sequence[Assignment]:
            return estimator.infer(replace(train, documents=tuple(docs)))

        return cls.from_training(train, assignments, spec, infer,
                                 int(estimator.n_action_topics), estimator, n_obj, truth_of,
                                 mapping, calibration)

    def detect(self, document: Document, assignment: Assignment,
               topic_classes: np.ndarray | None = None,
               exclude_video: str | None = None) -> Detection:
        """Algorithm 1 on one query at the calibrated threshold (object box not located)."""
        return detect(document, assignment, self.bank, self.spec, self.structure,
                      self.estimator, self.calibration.threshold, topic_classes, exclude_video)
