"""Settings of forgotten-action detection (the schema of ``conf/detect``), shared by the
evaluation and the watcher so both detect the same way.

The constants the paper fixes (the top three tuples of the paper's ranking, the 20% windows of
forget_score, the 50% rule of FA-Acc) are not settings. This module holds settings only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from wbtm.detection.locate import LocateSpec
from wbtm.features.frames import FRAME_RULES

__all__ = ["DetectSpec", "RANKINGS", "CLAIM_SCORES", "CALIBRATIONS", "THRESHOLD_VIDEOS"]

RANKINGS = ("structure", "paper")
PRESENCE_TERMS = ("evidence", "probability")
CLAIM_SCORES = ("presence", "forget_score")
CALIBRATIONS = ("pseudo", "labelled")
THRESHOLD_VIDEOS = ("forgotten", "all")


@dataclass(frozen=True)
class DetectSpec:
    """How Algorithm 1 runs (docs/design.md, *Eq. 3 and the forgotten-action ranking* and
    *Threshold and calibration*).

    Attributes
    ----------
    ranking : {"structure", "paper"}
        ``"structure"``: candidates ranked by what normal training videos showed
        (:mod:`wbtm.detection.ranking`: presence given the present topics, order and position,
        object); ``"paper"``: the estimator's Eq. 3.
    presence : {"evidence", "probability"}
        The ranking's presence term (:func:`wbtm.detection.ranking.expectation`): the log-odds
        the present topics add to a topic over its base rate, or log P(topic | present ones).
    claim_score : {"presence", "forget_score"}
        The score a detection is claimed on: the presence term of the chosen topic (needs
        ``ranking="structure"``), or the paper's forget_score.
    top_tuples : int
        How many best tuples forget_score chooses a training segment among (3: the paper).
    time_weight : float
        Weight of the order and position terms against the presence term.
    time_weights : tuple of float
        The weights the calibration tries (empty: keep ``time_weight``).
    presence_l2 : float
        L2 penalty of the presence regressions.
    frame_rule : {"start", "centre", "majority"}
        Which frames a run of clips covers ("majority" uses "start"), as the evaluation maps
        clips to frames.
    include_video_ends : bool
        Also try inserting the forgotten action before the first / after the last segment.
    min_run_clips : int
        Runs of fewer clips are merged into a neighbour first (1: never, the paper).
    calibration : {"pseudo", "labelled"}
        ``"pseudo"``: the threshold (and time weight) from pseudo-forgotten queries made from
        the training videos themselves, no forgotten-action labels; ``"labelled"``: the paper's
        rule, FA-Acc on the training videos chosen by ``threshold_videos``.
    forgotten_share : float
        Expected share of activities with a forgotten action: the weight of the
        pseudo-forgotten queries against the untouched videos in the calibration's accuracy.
    train_forgotten_share : float
        Expected share of the *training* videos that have a forgotten action themselves (a
        person recording their routine forgets on some days): the pseudo calibration counts
        their claims as forgotten queries' claims, not as false alarms
        (:func:`wbtm.detection.calibration.weighted_accuracy`). 0: every training video is
        normal.
    presence_range : tuple of float
        A topic is deleted to make a pseudo-forgotten query only when it is present in this
        share range of training videos (the ones a person can forget).
    threshold_videos : {"forgotten", "all"}
        ``calibration="labelled"``: the training videos it is chosen on.
    calibration_folds : int
        ``calibration="pseudo"``: each training video, and the pseudo queries cut from it, is
        ranked with a structure learned without its fold of the training videos (split into
        this many folds, or one per video when there are fewer), so that the calibration sees
        the presence evidence as a new video gets it; 0: one structure learned from every
        training video, the video's own included.
    locate : LocateSpec
        Locating the object in the last frame.
    """

    ranking: str = "structure"
    presence: str = "evidence"
    claim_score: str = "presence"
    top_tuples: int = 3
    time_weight: float = 1.0
    time_weights: tuple[float, ...] = (0.0, 0.5, 1.0, 2.0)
    presence_l2: float = 1.0
    frame_rule: str = "centre"
    include_video_ends: bool = False
    min_run_clips: int = 1
    calibration: str = "pseudo"
    forgotten_share: float = 0.5
    train_forgotten_share: float = 0.0
    presence_range: tuple[float, float] = (0.2, 0.8)
    threshold_videos: str = "forgotten"
    calibration_folds: int = 10
    locate: LocateSpec = field(default_factory=LocateSpec)

    def __post_init__(self) -> None:
        for name in ("time_weights", "presence_range"):  # OmegaConf gives lists
            object.__setattr__(self, name, tuple(float(v) for v in getattr(self, name)))
        _choice("ranking", self.ranking, RANKINGS)
        _choice("presence", self.presence, PRESENCE_TERMS)
        _choice("claim_score", self.claim_score, CLAIM_SCORES)
        _choice("calibration", self.calibration, CALIBRATIONS)
        _choice("threshold_videos", self.threshold_videos, THRESHOLD_VIDEOS)
        _choice("frame_rule", self.frame_rule, FRAME_RULES)
        if self.claim_score == "presence" and self.ranking != "structure":
            raise ValueError("detect.claim_score: 'presence' needs detect.ranking='structure' "
                             f"(found {self.ranking!r}); use claim_score=forget_score")
        if self.calibration_folds < 0 or self.calibration_folds == 1:
            raise ValueError(f"detect.calibration_folds: expected 0 or >= 2, found "
                             f"{self.calibration_folds}")
        if self.top_tuples < 1 or self.min_run_clips < 1:
            raise ValueError(f"detect.top_tuples / min_run_clips: expected >= 1, found "
                             f"{self.top_tuples} / {self.min_run_clips}")
        if self.time_weight < 0 or any(w < 0 for w in self.time_weights) or self.presence_l2 <= 0:
            raise ValueError("detect.time_weight(s): expected >= 0 and presence_l2 > 0")
        if not 0 < self.forgotten_share < 1:
            raise ValueError(f"detect.forgotten_share: expected in (0, 1), found "
                             f"{self.forgotten_share}")
        if not 0 <= self.train_forgotten_share < 1:
            raise ValueError(f"detect.train_forgotten_share: expected in [0, 1), found "
                             f"{self.train_forgotten_share}")
        lo, hi = self.presence_range if len(self.presence_range) == 2 else (-1.0, -1.0)
        if not 0 <= lo <= hi <= 1:
            raise ValueError(f"detect.presence_range: expected [lo, hi] in [0, 1], found "
                             f"{list(self.presence_range)}")


def _choice(name: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ValueError(f"detect.{name}: expected one of {allowed}, found {value!r}")
