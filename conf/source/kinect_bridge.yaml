# Template for a live Kinect v2 source. There is no built-in Kinect driver: point _target_ at
# your class (imported only when this config is used). It must yield
# wbtm.runtime.sources.Frame(index, time, color RGB uint8, depth uint16 mm, bodies (6,25,3),
# body_tracked (6,)) and have close(). Skeletons come from the Windows SDK (streamed) or a pose
# estimator; libfreenect2 alone gives colour and depth only.
_target_: ???        # e.g. my_robot.kinect.KinectV2Source
