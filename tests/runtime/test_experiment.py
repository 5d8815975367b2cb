"""The robot experiment's bookkeeping: the simulated design and the Table II summary."""

from __future__ import annotations

import pytest

from wbtm.runtime.experiment import ExperimentSpec, experiment_sim_spec, summarise


def test_the_simulated_design_has_24_forgotten_test_recordings():
    spec = experiment_sim_spec()
    assert {s.scene for s in spec.splits} == {"office", "kitchen"}
    assert all(s.test_forgotten == 12 and s.test_full == 0 for s in spec.splits)
    assert sum(s.test_forgotten for s in spec.splits) == 24
    assert all(s.train_forgotten > 0 for s in spec.splits)  # the threshold needs them


def _trial(scene, video, success, always, reminded, cls, box, oracle):
    return {"scene": scene, "video": video, "success": success, "success_always": always,
            "reminded": reminded, "candidate": True, "class_correct": cls,
            "box_correct": box, "oracle_success": oracle}


def test_summary_by_hand():
    trials = [_trial("office", "a", True, True, True, True, True, True),
              _trial("office", "a", False, True, False, True, True, True),
              _trial("kitchen", "b", False, False, True, False, False, None),
              _trial("kitchen", "c", False, False, False, False, False, False)]
    s = summarise(trials)
    assert s == {"trials": 4, "succ_rate": 0.25, "reminder_rate": 0.5,
                 "succ_rate_always_remind": 0.5, "candidate_rate": 1.0, "class_acc": 0.5,
                 "fo_acc": 0.5, "oracle_succ_rate": 2 / 3, "recordings": 3}
    with pytest.raises(ValueError, match="no trials"):
        summarise([])


def test_spec_validation():
    with pytest.raises(ValueError, match="min_trials"):
        ExperimentSpec(min_trials=0)
    assert ExperimentSpec(scenes=["office"]).scenes == ("office",)
