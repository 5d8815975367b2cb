"""Hyperparameters of the topic models (WBTM, CaTM, LDA) and of their training runs.

These dataclasses double as the Hydra config schema of the ``conf/model/`` and ``conf/train/``
groups: plain typed fields with defaults, converted 1:1 by ``OmegaConf.to_object``. This module
holds no tensors and runs nothing; validation of the values happens in :func:`validate_spec` and
:func:`validate_train_spec`, called by the estimator at ``fit`` time.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

__all__ = ["TopicModelSpec", "TrainSpec", "preset", "validate_spec", "validate_train_spec",
           "chain_seed", "MODEL_NAMES"]

MODEL_NAMES = ("wbtm", "catm", "lda")
TEMPORAL_WEIGHT_MODES = ("clip_overlap", "inverse_other_clips", "constant")
Z1_OBJECTS = ("marginal", "conditional")
WORD_TEMPERS = ("clip_overlap", "none")
INITS = ("lda", "windows")


@dataclass(frozen=True)
class TopicModelSpec:
    """What model to learn.

    The three models are switch sets of one sampler (see :func:`preset`):

    ============  ===========  ===============  ========  ============
    name          use_objects  use_correlation  use_time  sticky_chain
    ============  ===========  ===============  ========  ============
    ``wbtm``      True         True             True      True
    ``catm``      False        True             True      True
    ``lda``       True         False            False     False
    ============  ===========  ===============  ========  ============

    The field defaults below are the paper's model; :func:`preset` turns the temporal-coherence
    switches on for WBTM and CaTM.

    The LDA preset also scores forgotten-action candidates by the topic priors only
    (``forgotten_word_term = "none"``), as the paper's baseline does, and draws its topics in
    single precision (``draw_dtype = "float32"``, as tomotopy's LDA does).

    Attributes
    ----------
    name : str
        ``"wbtm"``, ``"catm"`` or ``"lda"``; only a label (the switches decide the model).
    n_action_topics : int
        K.
    n_object_topics : int
        P (ignored when ``use_objects`` is False).
    beta1, beta12 : float
        Symmetric Dirichlet priors of the human-word (phi1, K x Nw) and object-word
        (phi12, K x P x No) distributions; 0.01 in the paper.
    alpha : float
        Symmetric Dirichlet prior of pi1_d / pi2_d when ``use_correlation`` is False (LDA), and
        of the LDA sweeps that initialise every model (docs/design.md, *Initialisation*).
    use_objects, use_correlation, use_time : bool
        Object side (z2, phi12); logistic-normal prior v_d ~ N(mu, Sigma) through stick-breaking
        (else pi_d ~ Dir(alpha)); pairwise relative-time term Omega.
    temporal_weight : float
        Exponent c on the time term (docs/design.md, *Temporal weight*), applied per pair of clips
        as set by ``temporal_weight_mode``.
    temporal_weight_mode : str
        ``"clip_overlap"``: c times the share of a clip's frames it does not share with the next
        clip (step / clip length, from the documents' frame ranges; 1/20 for 20-frame clips at
        step 1, 1 for documents without ranges). With c = 1 a video's N_d - 1 heavily
        overlapping clips weigh as much as the (N_d - 1) / 20 non-overlapping clips that hold the
        same frames: the paper's untempered model corrected for the overlap only.
        ``"inverse_other_clips"``: c / (N_d - 1), the *mean* log Omega over the other clips,
        about one word's worth whatever the video's length. ``"constant"``: c for every pair
        (c = 1 is the paper's untempered model).
    time_pseudo_count : float
        Pseudo-pairs (in units of tempered pairs: each video's pairs are weighted by its
        temporal weight) used for each (k, l) table entry: Bernoulli b_kl = (n_after + a) /
        (n + 2 a), and mean / variance shrunk toward the pooled moments of the same branch with
        this weight (the fallback for pairs never seen).
    time_var_floor : float
        Lower bound on every variance of the time tables (normalised time units squared).
    time_normalise : bool
        Renormalise each half-normal branch of Omega over its half-line (adds -log Phi(+-mu/s)),
        so Omega is a proper density; False uses the paper's un-normalised b N(t | theta).
    sigma_reg : float
        Added to the diagonal of the moment estimate of Sigma (keeps it positive definite).
    mh_independence_steps : int
        Independence-sampler MH steps on v_d per sweep (proposal N(mu, Sigma), the paper's
        choice; one accept/reject for the whole vector).
    mh_random_walk_steps : int
        Extra random-walk MH steps per sweep (proposal N(v_d, (mh_rw_scale^2 / D) Sigma),
        symmetric, whole vector). Composing both kernels is exact; the random walk mixes
        where the independence sampler almost never accepts (videos with hundreds of clips).
    mh_rw_scale : float
        Random-walk step scale (see above).
    forgotten_word_term : str
        Word term of Eq. 3 in :meth:`TopicModel.forgotten_candidates`: ``"pair_mass"`` (log fraction
        of training clips assigned to (k, p); docs/design.md,
        *Eq. 3 and the forgotten-action ranking*) or ``"none"``.
    draw_dtype : str
        Precision of the draws made for all clips at once (z2; z1 without the time term):
        ``"float64"`` (default) or ``"float32"`` (about 2x faster, probabilities rounded to
        single precision, ~1e-7 relative). The z1 scan with the time term is always float64.
    time_term : str
        ``"running"`` (O(K) update per clip from running sufficient statistics) or ``"naive"``
        (direct sum over all other clips; for the benchmark and the equivalence test only).
    sticky_chain : bool
        The action-topics of a video form a sticky chain (docs/design.md, *Temporal
        coherence*): clip n keeps clip n-1's topic with probability 1 - eps, else draws one
        from pi1_d; each video's sequence is sampled in one block (forward filtering, backward
        sampling, the time term by Metropolis-Hastings). False: clips draw their topics
        independently (the paper).
    switch_prob : float
        eps: the chain's starting value, or its fixed value when ``sample_switch`` is False.
    sample_switch : bool
        Sample eps each sweep from its Beta conditional (prior Beta(``switch_prior_a``,
        ``switch_prior_b``)) given the chain's switches.
    switch_prior_a, switch_prior_b : float
        The Beta prior of eps (pseudo-counts of fresh draws and of kept topics).
    z1_objects : str
        ``"marginal"``: the action-topic update sums the object-topic out (sum_p pi2_dp
        phi12[k, p, wo]) and z2 is drawn given the new z1; ``"conditional"``: the paper's
        update given the clip's current z2 (WBTM's default, with ``object_chain``).
    word_temper : str
        ``"clip_overlap"``: every word likelihood is raised to tau = step / clip length (the
        share of a clip's frames it does not share with the next; 1/20 for 20-frame clips at
        step 1), so that a frame counts once rather than once per clip that holds it;
        ``"none"``: tau = 1 (the paper).
    word_temper_scale : float
        ``word_temper="clip_overlap"``: tau is this many times step / clip length (at most 1);
        1 counts every frame once.
    object_sharing : float
        lambda: phi12[k, p] ~ Dirichlet(beta12 + lambda m_p), m_p the object-word distribution
        of object-topic p pooled over action-topics (re-estimated each sweep, like Sigma), so an
        object-topic means the same objects under every action-topic; 0: the paper's symmetric
        Dirichlet(beta12).
    object_chain : bool
        The object-topics of a video form a sticky chain of their own (switch probability
        eps2, with the prior and starting value of eps), each video's sequence drawn in one
        block given the action-topics (docs/design.md, *Temporal coherence*); needs
        ``z1_objects = "conditional"`` (z2 can be summed out of the z1 update only while the
        clips' object-topics are independent). False: every clip draws its object-topic on its
        own (the paper).
    transitions : bool
        Learned topic transitions in the action-topic chain (needs ``sticky_chain``): a fresh
        draw after topic j comes from pi1_d with probability lam, else from row j of a K x K
        transition matrix A shared by all videos (docs/design.md, *Temporal coherence*); lam and
        A are sampled every sweep. False: every fresh draw comes from pi1_d.
    transition_prior : float
        The symmetric Dirichlet concentration of each row of A (lam has the Beta prior of eps).
    init : str
        How :meth:`TopicModel.fit` starts the action-topics (docs/design.md, *Initialisation*):
        ``"lda"``, random topics and ``train.init_lda_sweeps`` sweeps of plain LDA (the
        authors' code); ``"windows"``, each clip's nearest of K k-means centres of the
        human-word histograms of the clips within ``init_window`` positions of it, over the
        training videos (:func:`wbtm.models.params.window_topics`), and no LDA sweep (they
        would draw every clip's topic on its own again). Inference on new videos starts the
        same way either way (from the word likelihoods under the learned globals).
    init_window : int
        ``init="windows"``: clips on each side of a clip in its window.
    """

    name: str = "wbtm"
    n_action_topics: int = 20
    n_object_topics: int = 20
    beta1: float = 0.01
    beta12: float = 0.01
    alpha: float = 0.1
    use_objects: bool = True
    use_correlation: bool = True
    use_time: bool = True
    temporal_weight: float = 1.0
    temporal_weight_mode: str = "inverse_other_clips"
    time_pseudo_count: float = 1.0
    time_var_floor: float = 1e-4
    time_normalise: bool = True
    sigma_reg: float = 0.01
    mh_independence_steps: int = 1
    mh_random_walk_steps: int = 4
    mh_rw_scale: float = 0.5
    forgotten_word_term: str = "pair_mass"
    draw_dtype: str = "float64"
    time_term: str = "running"
    sticky_chain: bool = False
    switch_prob: float = 0.01
    sample_switch: bool = True
    switch_prior_a: float = 1.0
    switch_prior_b: float = 1.0
    z1_objects: str = "conditional"
    word_temper: str = "none"
    word_temper_scale: float = 1.0
    object_sharing: float = 0.0
    object_chain: bool = False
    transitions: bool = False
    transition_prior: float = 0.5
    init: str = "lda"
    init_window: int = 60

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class TrainSpec:
    """How to run the sampler.

    Attributes
    ----------
    n_sweeps : int
        Total Gibbs sweeps of ``fit`` (including burn-in).
    burn_in : int
        Sweeps before the phi counts start being averaged into the fitted globals.
    init_lda_sweeps : int
        Plain LDA sweeps (alpha, beta1, beta12 of the model spec) from random topics before the
        first model sweep (docs/design.md, *Initialisation*).
    checkpoint_every : int
        Sweeps between checkpoints when ``fit`` gets a ``checkpoint_dir`` (0: only at the end).
    infer_sweeps, infer_burn_in : int
        Sweeps of :meth:`TopicModel.infer` with the globals fixed, and how many of them are
        discarded before averaging marginals.
    seed : int
        Seed of the ``torch.Generator``; the same seed, config and device give the same result.
    n_chains : int
        Independent chains ``fit`` runs (the first from ``seed``, the others from seeds derived
        from it, :func:`chain_seed`); the fitted model is the chain with the highest mean joint
        log-likelihood over its post-burn-in sweeps (docs/design.md, *Several chains*). 1: one
        chain, as the paper. The topic models only: the HMM's EM runs once.
    device : str
        ``"cpu"`` or ``"cuda"`` (or ``"cuda:N"``).
    log_every : int
        Sweeps between TensorBoard images / texts (scalars are logged every sweep).
    """

    n_sweeps: int = 200
    burn_in: int = 100
    init_lda_sweeps: int = 3
    checkpoint_every: int = 10
    infer_sweeps: int = 60
    infer_burn_in: int = 20
    seed: int = 0
    n_chains: int = 4
    device: str = "cpu"
    log_every: int = 10

    def to_dict(self) -> dict:
        return asdict(self)


_COHERENT = dict(sticky_chain=True, z1_objects="marginal", word_temper="clip_overlap",
                 object_sharing=20.0, temporal_weight=0.3, init="windows")
"""The temporal-coherence switches (docs/design.md, *Temporal coherence*) and the time weight
c = 0.3 chosen with them (*Temporal weight*), and the windowed start (*Initialisation*): the
defaults of WBTM and CaTM, off (c = 1, random start and LDA sweeps) in their ``paper=True``
presets and in LDA. WBTM also chains its object-topics, with z1 then
updated given z2 (``_OBJECT_CHAIN``); the object switches do nothing in CaTM."""
_OBJECT_CHAIN = dict(object_chain=True, z1_objects="conditional")

_PRESETS = {
    "wbtm": dict(use_objects=True, use_correlation=True, use_time=True),
    "catm": dict(use_objects=False, use_correlation=True, use_time=True),
    "lda": dict(use_objects=True, use_correlation=False, use_time=False,
                forgotten_word_term="none", draw_dtype="float32"),
}


def preset(name: str, paper: bool = False, **overrides) -> TopicModelSpec:
    """The spec of model ``name`` ("wbtm", "catm", "lda") with ``overrides`` applied.

    WBTM and CaTM have the temporal-coherence switches on (a sticky action-topic chain sampled
    in blocks, words tempered by the clip overlap, object-topics shared across action-topics;
    WBTM also a sticky object-topic chain, with z1 updated given z2); ``paper=True`` gives the
    paper's model (every clip's topic drawn on its own, as :class:`TopicModelSpec`'s field
    defaults). LDA is the paper's
    baseline either way (the chain is an option for the ablation: ``sticky_chain=True``).
    """
    if name not in _PRESETS:
        raise ValueError(f"model name: expected one of {MODEL_NAMES}, found {name!r}")
    coherent = ({} if paper or name == "lda"
                else {**_COHERENT, **_OBJECT_CHAIN} if name == "wbtm" else _COHERENT)
    return replace(TopicModelSpec(name=name, **_PRESETS[name], **coherent), **overrides)


def _check(cond: bool, msg: str) -> None:
    if not cond:
        raise ValueError(msg)


def validate_spec(spec: TopicModelSpec) -> None:
    """Raise ``ValueError`` naming the first field with an illegal value."""
    _check(spec.name in MODEL_NAMES, f"model.name: expected one of {MODEL_NAMES}, "
                                     f"found {spec.name!r}")
    _check(spec.n_action_topics >= 2, f"model.n_action_topics: expected >= 2, "
                                      f"found {spec.n_action_topics}")
    _check(not spec.use_objects or spec.n_object_topics >= 1,
           f"model.n_object_topics: expected >= 1, found {spec.n_object_topics}")
    for f in ("beta1", "beta12", "alpha", "time_pseudo_count", "time_var_floor"):
        _check(getattr(spec, f) > 0, f"model.{f}: expected > 0, found {getattr(spec, f)}")
    _check(spec.temporal_weight >= 0, f"model.temporal_weight: expected >= 0, "
                                      f"found {spec.temporal_weight}")
    _check(spec.sigma_reg >= 0, f"model.sigma_reg: expected >= 0, found {spec.sigma_reg}")
    _check(spec.temporal_weight_mode in TEMPORAL_WEIGHT_MODES,
           f"model.temporal_weight_mode: expected one of {TEMPORAL_WEIGHT_MODES}, "
           f"found {spec.temporal_weight_mode!r}")
    _check(spec.forgotten_word_term in ("pair_mass", "none"),
           f"model.forgotten_word_term: expected 'pair_mass' or 'none', "
           f"found {spec.forgotten_word_term!r}")
    _check(spec.draw_dtype in ("float64", "float32"),
           f"model.draw_dtype: expected 'float64' or 'float32', found {spec.draw_dtype!r}")
    _check(spec.time_term in ("running", "naive"),
           f"model.time_term: expected 'running' or 'naive', found {spec.time_term!r}")
    _check(spec.mh_independence_steps >= 0 and spec.mh_random_walk_steps >= 0,
           "model.mh_*_steps: expected >= 0")
    _check(not spec.use_correlation or spec.mh_independence_steps + spec.mh_random_walk_steps > 0,
           "model.mh_independence_steps + mh_random_walk_steps: expected > 0 with "
           "use_correlation")
    _check(spec.mh_rw_scale > 0, f"model.mh_rw_scale: expected > 0, found {spec.mh_rw_scale}")
    _check(0 < spec.switch_prob <= 1, f"model.switch_prob: expected in (0, 1], "
                                      f"found {spec.switch_prob}")
    _check(not (spec.use_objects and spec.object_chain and spec.z1_objects == "marginal"),
           "model.object_chain: needs model.z1_objects=conditional (the object-topic is summed "
           "out of the action-topic update only while clips draw it independently)")
    for f in ("switch_prior_a", "switch_prior_b"):
        _check(getattr(spec, f) > 0, f"model.{f}: expected > 0, found {getattr(spec, f)}")
    _check(spec.z1_objects in Z1_OBJECTS, f"model.z1_objects: expected one of {Z1_OBJECTS}, "
                                          f"found {spec.z1_objects!r}")
    _check(spec.word_temper in WORD_TEMPERS, f"model.word_temper: expected one of "
                                             f"{WORD_TEMPERS}, found {spec.word_temper!r}")
    _check(spec.word_temper_scale > 0, f"model.word_temper_scale: expected > 0, "
                                        f"found {spec.word_temper_scale}")
    _check(spec.object_sharing >= 0, f"model.object_sharing: expected >= 0, "
                                     f"found {spec.object_sharing}")
    _check(not spec.transitions or spec.sticky_chain,
           "model.transitions: needs model.sticky_chain=true (they are the chain's switches)")
    _check(spec.transition_prior > 0, f"model.transition_prior: expected > 0, "
                                      f"found {spec.transition_prior}")
    _check(spec.init in INITS, f"model.init: expected one of {INITS}, found {spec.init!r}")
    _check(spec.init_window >= 1, f"model.init_window: expected >= 1, "
                                  f"found {spec.init_window}")


def validate_train_spec(train: TrainSpec) -> None:
    """Raise ``ValueError`` naming the first field with an illegal value."""
    _check(train.n_sweeps >= 1, f"train.n_sweeps: expected >= 1, found {train.n_sweeps}")
    _check(0 <= train.burn_in < train.n_sweeps,
           f"train.burn_in: expected in [0, n_sweeps={train.n_sweeps}), found {train.burn_in}")
    _check(train.init_lda_sweeps >= 0, f"train.init_lda_sweeps: expected >= 0, "
                                       f"found {train.init_lda_sweeps}")
    _check(train.checkpoint_every >= 0, f"train.checkpoint_every: expected >= 0, "
                                        f"found {train.checkpoint_every}")
    _check(train.infer_sweeps >= 1 and 0 <= train.infer_burn_in < train.infer_sweeps,
           f"train.infer_sweeps / infer_burn_in: expected infer_sweeps >= 1 and 0 <= "
           f"infer_burn_in < infer_sweeps, found {train.infer_sweeps} / {train.infer_burn_in}")
    _check(train.log_every >= 1, f"train.log_every: expected >= 1, found {train.log_every}")
    _check(train.n_chains >= 1, f"train.n_chains: expected >= 1, found {train.n_chains}")


def chain_seed(seed: int, chain: int) -> int:
    """The seed of chain ``chain`` of a fit seeded ``seed``: ``seed`` itself for chain 0 (one
    chain is the run it always was), else a seed derived from both (distinct across the chains
    of neighbouring seeds, unlike ``seed + chain``)."""
    if chain == 0:
        return int(seed)
    return int(np.random.SeedSequence([int(seed), int(chain)]).generate_state(1)[0])
