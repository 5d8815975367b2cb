# Runtime of wbtm-watch: the pan/tilt + laser device, safety, pointing, watching.
# Converts 1:1 into wbtm.runtime.spec.RuntimeSpec. One switch between hardware and simulator:
# serial_url (/dev/ttyACM0, socket://host:port, or ptsim:// for the rig simulator).
serial_url: /dev/ttyACM0
protocol: ascii              # ascii (wbtm firmware, docs/protocol.md) | maestro
camera: auto                 # pan/tilt camera: auto (sim with ptsim://, else 0) | sim | index | URL
device:
  baudrate: 115200
  reply_timeout_s: 0.2
  ready_timeout_s: 3.0       # the Arduino resets when the port opens (~1.6 s)
  retries: 2
  keepalive_s: 0.25          # heartbeat while the laser is on (firmware watchdog: 1000 ms)
  settle_tolerance_deg: 0.05
  settle_timeout_s: 2.0
  pan_channel: 0             # maestro only
  tilt_channel: 1
  laser_channel: 2
  pan_center_us: 1500.0
  pan_us_per_deg: 10.0
  tilt_center_us: 1500.0
  tilt_us_per_deg: 10.0
safety:
  pan_limits: [-60.0, 60.0]
  tilt_limits: [-30.0, 30.0]
  clamp: true
  max_speed_deg_s: 120.0
  speed_segment_s: 0.02
  max_laser_on_s: 15.0
  head_cone_deg: 10.0
  head_radius_m: 0.15
  interlock_step_deg: 0.5
  heads_stale_s: 1.0
  require_fresh_bodies: true   # no skeleton stream = no laser
  geometry:                    # pan/tilt head relative to the Kinect colour camera
    mount: [-0.08, 0.10, 0.0]
    base_yaw_deg: 2.0
    base_pitch_deg: -3.0
    lens_offset: [0.0, 0.0, 0.03]
    laser_offset: [0.0, -0.03, 0.0]
    laser_yaw_deg: 1.0
    laser_pitch_deg: 0.8
pointing:
  detector: orb              # orb | sift
  n_features: 1500
  ratio: 0.8
  ransac_px: 4.0
  min_inliers: 12
  local_margin: 0.6
  reference_width: 640
  deg_per_px: 0.1875         # hfov / width of the pan/tilt camera (60 deg / 320 px)
  gain: 0.8
  max_step_deg: 4.0
  center_tolerance: 0.5
  min_tolerance_px: 2.0
  spot_min_contrast: 25.0
  max_steps: 25
  max_seconds: 10.0
  settle_s: 0.1              # real cameras: let exposure settle after a move
  settle_tolerance_deg: 0.05
  settle_timeout_s: 1.0
watch:
  leave_s: 1.0
  idle_s: 5.0
  idle_speed_m_s: 0.05
  min_activity_s: 2.0
  point: true
  hold_s: 5.0
sim:
  seed: 0
  scene_width: 480
  n_objects: 4
  watchdog_ms: 1000
  camera: {width: 320, height: 240, hfov_deg: 60.0, k1: -0.08, noise_sigma: 2.0, exposure: 0.75}
  servo:
    speed_deg_s: 400.0
    pan_limits: [-90.0, 90.0]
    tilt_limits: [-45.0, 45.0]
    error_sigma_deg: 0.25
    scale_error: 0.03
  geometry:
    mount: [-0.08, 0.10, 0.0]
    base_yaw_deg: 2.0
    base_pitch_deg: -3.0
    lens_offset: [0.0, 0.0, 0.03]
    laser_offset: [0.0, -0.03, 0.0]
    laser_yaw_deg: 1.0
    laser_pitch_deg: 0.8
