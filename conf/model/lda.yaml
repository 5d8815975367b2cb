# LDA baseline: fixed Dirichlet(alpha) priors on pi, no time (objects kept, independent prior).
# Schema: wbtm.models.spec.TopicModelSpec (converted 1:1).
name: lda
n_action_topics: 20
n_object_topics: 20
beta1: 0.01
beta12: 0.01
alpha: 0.1
use_objects: true
use_correlation: false
use_time: false
temporal_weight: 1.0                # unused (use_time: false)
temporal_weight_mode: inverse_other_clips   # clip_overlap | inverse_other_clips | constant
time_pseudo_count: 1.0
time_var_floor: 0.0001
time_normalise: true
sigma_reg: 0.01
mh_independence_steps: 1
mh_random_walk_steps: 4
mh_rw_scale: 0.5
forgotten_word_term: none
draw_dtype: float32                 # single-precision draws (about 1e-7 relative), as tomotopy
time_term: running
sticky_chain: false                 # the paper's LDA (sticky_chain=true: the ablation)
switch_prob: 0.01
sample_switch: true
switch_prior_a: 1.0
switch_prior_b: 1.0
z1_objects: conditional
word_temper: none
word_temper_scale: 1.0              # tau = scale x step / clip length (at most 1)
object_sharing: 0.0
object_chain: false
transitions: false
transition_prior: 0.5
init: lda                           # random topics + train.init_lda_sweeps LDA sweeps (the paper's start)
init_window: 60                     # init=windows: clips on each side of a clip in its window
