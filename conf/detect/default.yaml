# Forgotten-action detection, Algorithm 1 (schema: wbtm.detection.spec.DetectSpec), shared by
# wbtm-eval, wbtm-train (which stores the calibration with the model) and wbtm-watch.
ranking: structure           # structure (learned from normal videos) | paper (Eq. 3)
presence: evidence           # evidence (log-odds the present topics add) | probability (log P)
claim_score: presence        # presence (the presence term of the chosen topic) | forget_score (paper)
top_tuples: 3                # best tuples forget_score chooses a training segment among
time_weight: 1.0             # order / position terms against presence (calibrated from time_weights)
time_weights: [0.0, 0.5, 1.0, 2.0]
presence_l2: 1.0
frame_rule: centre           # start | centre | majority: how clip topics become frame topics
include_video_ends: false    # also insert before the first / after the last segment
min_run_clips: 1             # merge shorter runs into a neighbour first (1: never)
calibration: pseudo          # pseudo (pseudo-forgotten training queries, no labels) | labelled (paper)
forgotten_share: 0.5         # expected share of activities with a forgotten action
train_forgotten_share: 0.0   # expected share of training videos with a forgotten action themselves
presence_range: [0.2, 0.8]   # topics present in this share of training videos can be forgotten
threshold_videos: forgotten  # calibration=labelled: forgotten | all training videos
calibration_folds: 10        # pseudo: structure learned without the video's fold (0: in-sample)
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
