# Evaluation protocol (schema: wbtm.eval.spec.EvalSpec). How detection runs is conf/detect.
# The paper's fixed thresholds (segment IoU > 0.4, forgotten segment > 50%, box IoU > 0.4, 20%
# windows) are constants in the code, not settings.
methods: [hmm, lda, catm, wbtm]
seeds: [0, 1, 2]
redraw_dictionaries: true    # seed s fits its own dictionaries (features.seed + s); false: one pair
oracle: none                 # none | labels (true segments) | supervised (a supervised HMM's): no model
n_action_topics_sweep: []    # e.g. [10, 15, 20, 25] for the metric-vs-K plots (Figs. 6-7)
n_pictures: 3
write_predictions: true
