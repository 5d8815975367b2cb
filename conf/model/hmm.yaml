# HMM baseline (wbtm.models.hmm.HMMSpec): a pair of independent chains, action states emitting
# the human word and the object word of each clip, object states emitting the object word.
name: hmm
n_action_topics: 20          # K action states (same key as the topic models, for sweeps)
n_object_topics: 20          # P object states
emission: categorical        # categorical (words) | gaussian (diagonal, per-clip features)
action_emits_objects: true   # action states also emit the object word (the paper's HMM)
n_iter: 50                   # maximum EM iterations
tol: 1.0e-05                 # stop when log-lik per token improves by less than this
start_pseudocount: 1.0       # added to expected counts in the M-step (0 = maximum likelihood)
transition_pseudocount: 1.0
self_transition_pseudocount: 0.0  # sticky prior on staying in a state (0: the paper's plain HMM)
emission_weight: 1.0         # emission likelihoods ^ this, in (0, 1] (1: the paper's HMM)
emission_pseudocount: 0.01
min_variance: 0.001          # added to Gaussian variances
init_window: 10              # +- clips of the word-histogram windows clustered at initialisation
init_max_clips: 5000         # clips used to fit the initial k-means centroids
kmeans_iter: 25
reseed_mass: 1.0             # re-seed a state with fewer expected clips than this (0 = never)
decode: posterior            # posterior (argmax of marginals) | viterbi
candidate_score: insertion_ratio   # insertion_ratio | path (forgotten-action candidates)
max_batch_cells: 2000000     # videos x longest length per forward-backward batch
seed: 0
device: cpu
dtype: float64               # float64 | float32
checkpoint_every: 10
progress: false
