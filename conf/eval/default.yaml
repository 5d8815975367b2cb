# Evaluation protocol (schema: wbtm.eval.spec.EvalSpec). The paper's fixed thresholds (segment
# IoU > 0.4, forgotten segment > 50%, box IoU > 0.4, top three tuples, 20% windows) are
# constants in the code, not settings.
methods: [hmm, lda, catm, wbtm]
seeds: [0, 1, 2]
frame_rule: centre           # start | centre | majority: how clip topics become frame topics
threshold_videos: forgotten  # forgotten | all: training videos the forget_score threshold is chosen on
include_video_ends: false    # also insert before the first / after the last segment
min_run_clips: 1             # detector merges shorter runs into a neighbour first (1: never, the paper)
n_action_topics_sweep: []    # e.g. [10, 15, 20, 25] for the metric-vs-K plots (Figs. 6-7)
n_pictures: 3
write_predictions: true
locate:
  method: slic               # slic | felzenszwalb | none (return the query's object box as is)
  n_segments: 300
  compactness: 10.0
  felzenszwalb_scale: 100.0
  max_side: 480
  search_margin: 0.5
  color_threshold: 20.0
  min_inside: 0.5
  change: true               # first: what appeared in depth since the activity's first frames
  background_frames: 30
  change_depth_m: 0.06
  change_person_m: 0.3
  change_min_px: 12
