# WBTM (Watch-Bot Topic Model): objects, correlated priors, relative time.
# Schema: wbtm.models.spec.TopicModelSpec (converted 1:1).
name: wbtm
n_action_topics: 20
n_object_topics: 20
beta1: 0.01
beta12: 0.01
alpha: 0.1
use_objects: true
use_correlation: true
use_time: true
temporal_weight: 0.3                # c: docs/design.md, *Temporal weight*
temporal_weight_mode: inverse_other_clips   # clip_overlap | inverse_other_clips | constant
time_pseudo_count: 1.0
time_var_floor: 0.0001
time_normalise: true
sigma_reg: 0.01
mh_independence_steps: 1
mh_random_walk_steps: 4
mh_rw_scale: 0.5
forgotten_word_term: pair_mass
draw_dtype: float64
time_term: running
# temporal coherence (docs/design.md, *Temporal coherence*); model=wbtm_paper turns it off
sticky_chain: true                  # a sticky action-topic chain per video, sampled in blocks
switch_prob: 0.01                   # eps, the chain's switch probability: its starting value
sample_switch: true                 # eps sampled from its Beta conditional every sweep
switch_prior_a: 1.0                 # Beta prior of eps
switch_prior_b: 1.0
z1_objects: conditional             # z1 updated given z2 (marginal: z2 summed out, no object chain)
word_temper: clip_overlap           # word likelihoods ^ (step / clip length) (none: the paper)
word_temper_scale: 1.0              # tau = scale x step / clip length (at most 1)
object_sharing: 20.0                # phi12[k, p] shrunk toward object-topic p's pooled words
object_chain: true                  # a sticky object-topic chain too (needs z1_objects: conditional)
transitions: false                  # learned topic transitions in the chain (docs/design.md)
transition_prior: 0.5               # Dirichlet concentration of each transition row
init: windows                       # start: k-means of windowed word histograms (lda: random + LDA sweeps)
init_window: 60                     # init=windows: clips on each side of a clip in its window
