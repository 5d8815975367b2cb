# Simulated dataset with the published protocol counts (Wu et al. ICRA 2016, Section V):
# office 87 + 10 train / 10 + 89 test, kitchen 119 + 10 / 20 + 113; real-life pace videos.
preset: paper
seed: 0
splits:
  - {scene: office, train_full: 87, train_forgotten: 10, test_full: 10, test_forgotten: 89}
  - {scene: kitchen, train_full: 119, train_forgotten: 10, test_full: 20, test_forgotten: 113}
duration_scale: 0.7
max_actions: 0               # 0: the scene grammar's maximum (7)
render: true
color_size: [480, 270]
depth_size: [256, 212]
jpeg_quality: 90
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
