# wbtm-features: clips, skeleton and object features, dictionaries (schema: wbtm.features.spec.FeaturesSpec).
# Paper defaults: 20-frame clips at step 1, 500 human-words and 500 object-words.
# n_jobs and device do not change results and are not part of the cache key.
clip_length: 20
clip_step: 1
n_human_words: 500
n_object_words: 500
kmeans_iters: 50
kmeans_batch: 8192
kmeans_max_samples: 60000
kmeans_tol: 0.0001
standardize: true
human_pca_dims: 128
object_pca_dims: 64
n_jobs: 1
seed: 0
device: cpu
skeleton:
  use_inferred: true
  rotate: true
  yaw_smoothing: 5
objects:
  enabled: true
  work_width: 256
  color_reduce: 4
  hand_reach_m: 0.35
  hand_distance_m: 0.25
  hand_distance_px: 40.0
  body_radius_m: 0.11
  torso_radius_m: 0.2
  hand_radius_m: 0.04
  hand_margin_m: 0.03
  person_margin_m: 0.08
  depth_edge_slope: 2.0
  depth_max_m: 4.5
  superpixel: slic
  superpixel_size_px: 30
  slic_compactness: 10.0
  felzenszwalb_scale: 50.0
  background: mog2
  background_history: 300
  background_threshold: 16.0
  background_learning_rate: -1.0
  min_foreground_fraction: 0.3
  min_region_px: 12
  grow_depth_m: 0.1
  max_region_fraction: 0.5
  orb_features: 150
  ransac_threshold_px: 3.0
  min_inliers: 6
  match_iou: 0.2
  max_track_gap: 5
  link_distance: 1.0
  min_clip_coverage: 0.15
  clip_prefer_end: true
  descriptor_size: 32
  descriptor_frames: 0
