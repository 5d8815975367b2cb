# The paper's CaTM: every clip draws its action-topic on its own (no object words),
# untempered words, no object sharing. model=catm is the default, with temporal coherence
# (docs/design.md, *Temporal coherence*). Schema: wbtm.models.spec.TopicModelSpec (1:1).
name: catm
n_action_topics: 20
n_object_topics: 20
beta1: 0.01
beta12: 0.01
alpha: 0.1
use_objects: false
use_correlation: true
use_time: true
temporal_weight: 1.0                # c: docs/design.md, *Temporal weight*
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
sticky_chain: false                 # the paper: every clip draws its action-topic on its own
switch_prob: 0.01
sample_switch: true
switch_prior_a: 1.0
switch_prior_b: 1.0
z1_objects: conditional
word_temper: none
object_sharing: 0.0
