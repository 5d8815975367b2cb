#!/usr/bin/env python
"""The paper's robotic experiment (Table II) in simulation: see ``wbtm.runtime.experiment``.

    python scripts/robot_experiment.py --out runs/robot            # simulate, train WBTM, 24 trials
    python scripts/robot_experiment.py --out runs/robot --model hmm --sweeps 20
    python scripts/robot_experiment.py --out runs/robot --data-root DATA \
        --checkpoint office=RUN/office/model.pt --corpus office=FEAT/office ...

Writes ``robot_experiment.json`` (Succ-Rate overall and per scene) and ``trials.jsonl``.
"""

from __future__ import annotations

import argparse
import json
import sys


def _pairs(items: list[str], what: str) -> dict[str, str]:
    out = {}
    for it in items:
        scene, sep, path = it.partition("=")
        if not sep or not scene or not path:
            sys.exit(f"--{what}: expected SCENE=PATH, found {it!r}")
        out[scene] = path
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--data-root", default=None, help="dataset (default: simulate one)")
    p.add_argument("--model", default="wbtm", choices=["wbtm", "catm", "lda", "hmm"])
    p.add_argument("--n-action-topics", type=int, default=None)
    p.add_argument("--n-object-topics", type=int, default=None)
    p.add_argument("--sweeps", type=int, default=None,
                   help="Gibbs sweeps (topic models; burn-in half) or EM iterations (hmm)")
    p.add_argument("--checkpoint", action="append", default=[], metavar="SCENE=PATH")
    p.add_argument("--corpus", action="append", default=[], metavar="SCENE=DIR")
    p.add_argument("--min-trials", type=int, default=24)
    p.add_argument("--test-forgotten", type=int, default=12,
                   help="forgotten test recordings simulated per scene")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-oracle", action="store_true", help="skip pointing at the true box")
    a = p.parse_args(argv)

    import torch

    torch.set_num_threads(1)
    from wbtm.models.spec import TrainSpec
    from wbtm.runtime.experiment import ExperimentSpec, experiment_sim_spec, run_robot_experiment

    changes = {k: v for k, v in (("n_action_topics", a.n_action_topics),
                                 ("n_object_topics", a.n_object_topics)) if v is not None}
    train = TrainSpec()
    if a.model == "hmm":
        from wbtm.models.hmm import HMMSpec

        if a.sweeps:
            changes["n_iter"] = a.sweeps
        model = HMMSpec(**changes)
    else:
        from wbtm.models.spec import preset

        model = preset(a.model, **changes)
        if a.sweeps:
            train = TrainSpec(n_sweeps=a.sweeps, burn_in=a.sweeps // 2)
    sim = None if a.data_root else experiment_sim_spec(a.test_forgotten, seed=a.seed,
                                                       progress=False)
    result = run_robot_experiment(
        a.out, a.data_root, sim=sim, model=model, train=train,
        checkpoints=_pairs(a.checkpoint, "checkpoint"), corpora=_pairs(a.corpus, "corpus"),
        spec=ExperimentSpec(min_trials=a.min_trials, seed=a.seed, oracle=not a.no_oracle))
    print(json.dumps({"overall": result["overall"], "scenes": result["scenes"]}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
