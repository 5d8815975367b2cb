"""Forgotten-action detection (Algorithm 1 of the paper): segments and segmentation points, the
bank of training segments, candidate ranking, forget_score, the threshold's calibration and
locating the object. Called by the evaluation (:mod:`wbtm.eval`) and by the watcher
(:mod:`wbtm.runtime`); it sits below both and knows neither.

Modules: :mod:`~wbtm.detection.segments`, :mod:`~wbtm.detection.bank`,
:mod:`~wbtm.detection.score`, :mod:`~wbtm.detection.detect`,
:mod:`~wbtm.detection.calibration`, :mod:`~wbtm.detection.locate`.
"""
