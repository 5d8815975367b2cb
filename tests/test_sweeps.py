"""Sweeps: every launcher and experiment config composes, sweep_k expands to the documented
grid, tiny multiruns really run through submitit (local) and joblib, and collect_sweep pools
hand-made results.json files to the figures worked out by hand."""

from __future__ import annotations

import importlib.util
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from hydra import compose, initialize_config_module
from hydra.core.global_hydra import GlobalHydra

from tests.conftest import load_script
from wbtm.eval.report import write_json
from wbtm.eval.sweep import collect_sweep, merge_seeds, pool_mean_std, split_overrides

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"
LAUNCHERS = sorted(p.stem for p in (CONF / "hydra" / "launcher").glob("*.yaml"))
EXPERIMENTS = sorted(p.stem for p in (CONF / "experiment").glob("*.yaml"))

# launcher config -> (plugin module, the class its _target_ names)
PLUGIN = {
    "joblib_local": ("hydra_plugins.hydra_joblib_launcher", "JoblibLauncher"),
    "slurm": ("hydra_plugins.hydra_submitit_launcher", "SlurmLauncher"),
    "slurm_local": ("hydra_plugins.hydra_submitit_launcher", "LocalLauncher"),
}


def _has(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:
        return False


def _compose(app: str, overrides: list[str]):
    import wbtm.cli.evaluate  # noqa: F401  (registers eval_schema)
    import wbtm.cli.train  # noqa: F401  (registers train_schema)

    GlobalHydra.instance().clear()
    with initialize_config_module("wbtm.conf", version_base="1.3"):
        return compose(app, overrides=overrides, return_hydra_config=True)


def test_every_launcher_config_is_known():
    assert LAUNCHERS == sorted(PLUGIN), "a launcher config without a test entry (or one missing)"


@pytest.mark.parametrize("app", ["train", "eval"])
@pytest.mark.parametrize("launcher", LAUNCHERS)
def test_launcher_configs_compose(launcher, app):
    module, cls = PLUGIN[launcher]
    if not _has(module):
        pytest.skip(f"{module} not installed (pip install -e '.[launchers]')")
    cfg = _compose(app, [f"hydra/launcher={launcher}"])
    node = cfg.hydra.launcher
    assert node._target_.endswith("." + cls)
    if launcher == "joblib_local":
        assert node.n_jobs == 2 and node.backend == "loky"
    else:
        for key in ("timeout_min", "cpus_per_task", "mem_gb", "gpus_per_node", "nodes"):
            assert key in node, key
        assert node.submitit_folder == f"{cfg.hydra.sweep.dir}/.submitit/%j"
    if launcher == "slurm":
        assert node.partition is None and node.account is None
        assert node.timeout_min == 240 and node.cpus_per_task == 4 and node.mem_gb == 16
        cfg = _compose(app, ["hydra/launcher=slurm", "hydra.launcher.partition=gpu",
                             "hydra.launcher.timeout_min=30"])
        assert cfg.hydra.launcher.partition == "gpu" and cfg.hydra.launcher.timeout_min == 30


def test_slurm_config_renders_an_sbatch_header():
    """Every key of conf/hydra/launcher/slurm.yaml is one submitit turns into sbatch options
    (rendered with submitit's own sbatch writer; no cluster needed)."""
    import inspect

    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    slurm = pytest.importorskip("submitit.slurm.slurm")
    make = getattr(slurm, "_make_sbatch_string", None)
    if make is None:
        pytest.skip("this submitit has no _make_sbatch_string")
    cfg = _compose("eval", ["hydra/launcher=slurm", "hydra.launcher.partition=gpu",
                            "hydra.launcher.account=proj42", "hydra.launcher.gpus_per_node=1",
                            "hydra.launcher.setup=[module load python]"])
    node = {k: v for k, v in cfg.hydra.launcher.items()
            if k not in ("_target_", "submitit_folder", "max_num_timeout", "name")}
    rename = slurm.SlurmExecutor._equivalence_dict()
    params = {rename.get(k, k): v for k, v in node.items()}
    accepted = set(inspect.signature(make).parameters)
    assert set(params) <= accepted, sorted(set(params) - accepted)
    params["mem"] = slurm._convert_mem(params["mem"])
    text = make("python -c pass", "/tmp/sub", job_name="wbtm_eval", **params)
    for line in ("#SBATCH --partition=gpu", "#SBATCH --time=240", "#SBATCH --cpus-per-task=4",
                 "#SBATCH --mem=16GB", "#SBATCH --account=proj42", "#SBATCH --gpus-per-node=1",
                 "module load python"):
        assert line in text, (line, text)
    assert "--qos" not in text  # null keys are left out


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_experiment_configs_compose_into_specs(experiment):
    from wbtm.config import to_spec
    from wbtm.eval.spec import EvalSpec
    from wbtm.models.registry import model_spec, train_spec

    cfg = _compose("eval", [f"experiment={experiment}"])
    spec = to_spec(cfg.eval, EvalSpec, "eval")
    train_spec(cfg.train)
    for method in spec.methods:
        model_spec(cfg.models[method])


def _sweep_jobs(extra: list[str]) -> list[list[str]]:
    """The job override lists Hydra's basic sweeper makes for ``-m experiment=sweep_k *extra``
    (the sweeper's own rule: a parameter given on the command line replaces its list)."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    params = _compose("eval", ["experiment=sweep_k"]).hydra.sweeper.params
    given = {o.split("=", 1)[0] for o in extra}
    args = ["experiment=sweep_k"] + [f"{k}={v}" for k, v in params.items() if k not in given]
    parsed = OverridesParser.create().parse_overrides(args + extra)
    return [job for batch in BasicSweeper.split_arguments(parsed, None) for job in batch]


def test_sweep_k_expands_to_the_documented_grid():
    from wbtm.config import to_spec
    from wbtm.eval.spec import EvalSpec
    from wbtm.models.registry import model_spec

    jobs = _sweep_jobs([])
    assert len(jobs) == 4 * 3 * 3
    grid = {tuple(sorted(o for o in job if o != "experiment=sweep_k")) for job in jobs}
    assert grid == {(f"eval.seeds=[{s}]", f"models.wbtm.temporal_weight={w}",
                     f"n_action_topics={k}")
                    for k in (10, 15, 20, 25) for w in (0.3, 1.0, 3.0) for s in (0, 1, 2)}
    for job in (jobs[0], jobs[-1]):  # the overrides reach the specs the app builds
        cfg = _compose("eval", job)
        spec = to_spec(cfg.eval, EvalSpec, "eval")
        wbtm, catm = model_spec(cfg.models.wbtm), model_spec(cfg.models.catm)
        assert catm.temporal_weight == 0.3  # the swept temporal weight is WBTM's alone
        found = {f"eval.seeds=[{spec.seeds[0]}]", f"n_action_topics={cfg.n_action_topics}",
                 f"models.wbtm.temporal_weight={wbtm.temporal_weight}"}
        assert len(spec.seeds) == 1 and found == set(job) - {"experiment=sweep_k"}
    small = _sweep_jobs(["n_action_topics=10,20", "eval.seeds=[0]"])
    assert len(small) == 2 * 3
    with_p = _sweep_jobs(["n_object_topics=10,20"])
    assert len(with_p) == 72
    cfg = _compose("eval", with_p[-1])
    assert cfg.n_object_topics in (10, 20)


def _train_multirun(tmp_path: Path, launcher: str) -> Path:
    exe = Path(sys.executable).parent / "wbtm-train"
    if not exe.is_file():
        pytest.skip(f"{exe} not installed (pip install -e .)")
    sweep = tmp_path / "sweep"
    env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", HYDRA_FULL_ERROR="1")
    cmd = [str(exe), "-m", f"hydra/launcher={launcher}", "train=quick", "generate.n_docs=8",
           "generate.n_clips=30", "model=lda,hmm", f"hydra.sweep.dir={sweep}"]
    proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return sweep


def _check_jobs(sweep: Path) -> None:
    from wbtm.models.hmm import HMM
    from wbtm.models.registry import load_estimator
    from wbtm.models.topic_model import TopicModel

    expected = {"model=lda": TopicModel, "model=hmm": HMM}
    found = {}
    for job in ("0", "1"):
        overrides = yaml.safe_load((sweep / job / ".hydra" / "overrides.yaml").read_text())
        which = next(o for o in overrides if o.startswith("model="))
        model = load_estimator(sweep / job / "generated" / "model.pt")
        assert isinstance(model, expected[which]), (job, which, type(model))
        found[which] = job
    assert set(found) == set(expected)
    assert (sweep / "multirun.yaml").is_file()
    # the launcher changes nothing: the same fit in this process gives the same model
    from wbtm.cli.train import load_corpora
    from wbtm.models.registry import build_estimator, model_spec, train_spec

    cfg = _compose("train", ["train=quick", "model=lda", "generate.n_docs=8",
                             "generate.n_clips=30"])
    spec = model_spec(cfg.model)
    (corpus,) = load_corpora(cfg, spec).values()
    here = build_estimator(spec, train_spec(cfg.train)).fit(corpus)
    there = load_estimator(sweep / found["model=lda"] / "generated" / "model.pt")
    assert np.array_equal(here.log_phi1_.numpy(), there.log_phi1_.numpy())


def test_multirun_through_submitit_local(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    sweep = _train_multirun(tmp_path, "slurm_local")
    _check_jobs(sweep)
    logs = list((sweep / ".submitit").glob("*/*_log.out"))
    assert len(logs) == 2  # two submitit jobs, each with its own log


def test_multirun_through_joblib(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_joblib_launcher")
    _check_jobs(_train_multirun(tmp_path, "joblib_local"))


# --- collect_sweep on hand-made results.json files -------------------------------------------


def _entry(values: list[float], fo: bool = True) -> dict:
    """A results.json entry for per-seed values of every metric (fo_acc null when not fo)."""
    v = np.asarray(values, float)
    std = float(np.std(v, ddof=1)) if len(v) > 1 else 0.0
    entry = {k: float(v.mean()) for k in ("seg_acc", "seg_ap", "frame_acc", "fa_acc")}
    entry["fo_acc"] = float(v.mean()) if fo else None
    entry["std"] = {k: std for k in ("seg_acc", "seg_ap", "frame_acc", "fa_acc")}
    entry["std"]["fo_acc"] = std if fo else None
    entry["seeds"] = len(values)
    return entry


def _job(sweep: Path, num: int, overrides: list[str], results: dict) -> None:
    job = sweep / str(num)
    (job / ".hydra").mkdir(parents=True)
    (job / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    write_json(job / "results.json", results)


def test_pool_mean_std_matches_the_pooled_sample():
    rng = np.random.default_rng(3)
    parts = [rng.random(n) for n in (1, 2, 5)]
    whole = np.concatenate(parts)
    m, s = pool_mean_std([len(p) for p in parts], [p.mean() for p in parts],
                         [np.std(p, ddof=1) if len(p) > 1 else None for p in parts])
    assert math.isclose(m, whole.mean()) and math.isclose(s, np.std(whole, ddof=1))
    assert pool_mean_std([1], [0.5], [None]) == (0.5, 0.0)
    assert pool_mean_std([2, 1], [None, None], [None, None]) == (None, None)
    assert pool_mean_std([2, 1], [0.5, 0.2], [None, 0.0])[1] is None  # unknown spread


def test_split_overrides_keeps_lists_whole():
    s = "experiment=sweep_k eval.methods=[hmm, lda] ~features=null +x.y=1 n_action_topics=10"
    assert split_overrides(s) == ["experiment=sweep_k", "eval.methods=[hmm, lda]",
                                  "~features=null", "+x.y=1", "n_action_topics=10"]
    assert split_overrides("") == []


def test_collect_sweep_pools_seeds(tmp_path):
    sweep = tmp_path / "multirun"
    # K=10: seeds 0 and 1 in one job each, seed 2 in a third; K=20: one job with two seeds.
    # wbtm per-seed values at K=10: 0.2, 0.4, 0.6 -> 40.0 ± 20.0; catm has no fo_acc.
    for num, (seeds, wb, ca) in enumerate([("[0]", [0.2], [0.1]), ("[1]", [0.4], [0.3]),
                                           ("[2]", [0.6], [0.5])]):
        _job(sweep, num, ["experiment=sweep_k", "n_action_topics=10", f"eval.seeds={seeds}"],
             {"wbtm": {"office": _entry(wb)}, "catm": {"office": _entry(ca, fo=False)}})
    _job(sweep, 10, ["experiment=sweep_k", "n_action_topics=20", "eval.seeds=[0,1]"],
         {"wbtm": {"office": _entry([0.5, 0.7])}, "catm": {"office": _entry([0.25, 0.25],
                                                                           fo=False)}})
    table = collect_sweep(sweep)
    lines = table.splitlines()
    assert lines[0] == (f"Sweep `{sweep}`: 4 jobs, all with `experiment=sweep_k`; jobs "
                        "differing only in eval.seeds, train.seed pooled.")
    rows = [line for line in lines if line.startswith("| 0") or line.startswith("| 10")]
    assert rows == [
        "| 0,1,2 | n_action_topics=10 | WBTM | office | 40.0 ± 20.0 | 40.0 ± 20.0 | "
        "40.0 ± 20.0 | 40.0 ± 20.0 | 40.0 ± 20.0 | 3 |",
        "| 0,1,2 | n_action_topics=10 | CaTM | office | 30.0 ± 20.0 | 30.0 ± 20.0 | "
        "30.0 ± 20.0 | 30.0 ± 20.0 | - | 3 |",
        "| 10 | n_action_topics=20 | WBTM | office | 60.0 ± 14.1 | 60.0 ± 14.1 | 60.0 ± 14.1 | "
        "60.0 ± 14.1 | 60.0 ± 14.1 | 2 |",
        "| 10 | n_action_topics=20 | CaTM | office | 25.0 ± 0.0 | 25.0 ± 0.0 | 25.0 ± 0.0 | "
        "25.0 ± 0.0 | - | 2 |",
    ]
    per_job = collect_sweep(sweep, merge=False).splitlines()
    runs = [line.split(" | ")[0] for line in per_job if line.startswith("| ") and "---" not in
            line and not line.startswith("| run")]
    assert runs == ["| 0", "| 0", "| 1", "| 1", "| 2", "| 2", "| 10", "| 10"]  # 10 after 2
    assert any(line.startswith("| 1 | n_action_topics=10 eval.seeds=[1] | WBTM | office | "
                               "40.0 ± 0.0 |") for line in per_job)


def test_merge_seeds_warns_on_a_repeated_seed():
    rows = [{"run": r, "overrides": "k=1 eval.seeds=[0]", "method": "wbtm", "scene": "s",
             "seg_acc": v, "std": {"seg_acc": 0.0}, "seeds": 1} for r, v in (("0", .2), ("1", .4))]
    with pytest.warns(UserWarning, match="repeat a seed"):
        merged = merge_seeds(rows)
    assert len(merged) == 1 and merged[0]["run"] == "0,1" and merged[0]["seeds"] == 2
    assert math.isclose(merged[0]["seg_acc"], 0.3)
    # the order of the overrides does not matter; a different value does
    rows[1]["overrides"] = "eval.seeds=[1] j=2 k=1"
    rows[0]["overrides"] = "k=1 j=2 eval.seeds=[0]"
    assert [m["overrides"] for m in merge_seeds(rows)] == ["k=1 j=2"]
    rows[1]["overrides"] = "eval.seeds=[1] j=3 k=1"
    assert len(merge_seeds(rows)) == 2


def test_collect_sweep_script(tmp_path, capsys):
    script = load_script("collect_sweep")
    assert script.main([str(tmp_path / "missing")]) == 2
    assert "no such sweep folder" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert script.main([str(tmp_path / "empty")]) == 2
    assert "no results.json" in capsys.readouterr().err
    sweep = tmp_path / "sweep"
    _job(sweep, 0, ["eval.seeds=[0]"], {"hmm": {"kitchen": _entry([0.125])}})
    out = tmp_path / "out" / "table.md"
    assert script.main([str(sweep), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed == out.read_text()
    assert "| 0 | - | HMM | kitchen | 12.5 ± 0.0 |" in printed


@pytest.mark.slow
def test_eval_multirun_then_collect(tmp_path):
    """The whole chain on a tiny simulated scene: ``wbtm-eval -m experiment=sweep_k`` with a
    2 x 2 grid (K x seed), then collect_sweep pools each K's two seed jobs."""
    exe = Path(sys.executable).parent / "wbtm-eval"
    if not exe.is_file():
        pytest.skip(f"{exe} not installed (pip install -e .)")
    sweep = tmp_path / "sweep"
    tiny = ["sim.splits=[{scene:office,train_full:2,train_forgotten:2,test_full:1,"
            "test_forgotten:1}]", "sim.duration_scale=0.12", "sim.max_actions=3",
            "sim.color_size=[96,54]", "sim.depth_size=[64,53]", "sim.n_jobs=1",
            "sim.progress=false", "features.n_human_words=16", "features.n_object_words=8",
            "features.kmeans_iters=10", "features.human_pca_dims=16",
            "features.object_pca_dims=8", "train=quick", "eval.methods=[lda,wbtm]",
            "eval.n_pictures=0"]
    cmd = [str(exe), "-m", "experiment=sweep_k", "n_action_topics=6,8",
           "models.wbtm.temporal_weight=1.0", "eval.seeds=[0],[1]", f"cache_dir={tmp_path}",
           f"hydra.sweep.dir={sweep}", *tiny]
    env = dict(os.environ, OMP_NUM_THREADS="1", HYDRA_FULL_ERROR="1")
    proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=900)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    per_job = {}
    for job in sorted(p for p in sweep.iterdir() if p.name.isdigit()):
        overrides = yaml.safe_load((job / ".hydra" / "overrides.yaml").read_text())
        k = next(o for o in overrides if o.startswith("n_action_topics="))
        per_job.setdefault(k, []).append(json.loads((job / "results.json").read_text()))
    assert sorted(per_job) == ["n_action_topics=6", "n_action_topics=8"]
    table = collect_sweep(sweep)
    for k, results in per_job.items():
        assert len(results) == 2
        for method in ("lda", "wbtm"):
            vals = [r[method]["office"]["frame_acc"] for r in results]
            row = next(line for line in table.splitlines()
                       if f"| {k} |" in line and f"| {method.upper()} |" in line)
            cells = row.split(" | ")
            assert cells[-1].strip(" |") == "2"  # two seeds pooled
            mean, std = (float(x) for x in cells[6].split(" ± "))
            assert math.isclose(mean, round(100 * np.mean(vals), 1), abs_tol=0.051)
            assert math.isclose(std, round(100 * np.std(vals, ddof=1), 1), abs_tol=0.051)
