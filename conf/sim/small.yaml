# Small simulated dataset for tests and the demo: both scenes, short videos, reduced resolution.
preset: small
seed: 0
splits:
  - {scene: office, train_full: 10, train_forgotten: 3, test_full: 2, test_forgotten: 5}
  - {scene: kitchen, train_full: 10, train_forgotten: 3, test_full: 2, test_forgotten: 5}
duration_scale: 0.25         # quick; forgettable actions are then shorter than a clip (see bench.yaml)
max_actions: 4               # the scene grammars allow up to 7
render: true
color_size: [480, 270]
depth_size: [256, 212]
jpeg_quality: 90
# difficulty knobs
noise_scale: 1.0
inferred_rate: 0.04
subject_variation: 1.0
view_jitter: 1.0
motion_variation: 1.0
fidget_prob: 0.3
depth_noise_mm: 1.5
color_noise: 3.0
n_jobs: 2
progress: true
