# Tracker settings for the synthetic ZED 2 camera of ipb_sim.camera (config/zed2_bench.yaml).
# camera: the thesis's ZED 2 left-image intrinsics (section 6.3.2), 1280x720; frame rate
#   assumed for unstamped frames; rolling-shutter readout [s] to compensate (0: global shutter,
#   as the synthetic camera renders by default; measure it for a real sensor).
# markers: OpenCV HSV band of the blue paint (H 0-179); areas in px; pendulum_length = pivot to
#   bob marker [m] (thesis table 4.1); frames whose marker distance is off by more than
#   length_tolerance (relative) give no estimate.
# plane.homography: undistorted normalised image -> pendulum plane (X, Y) [m], fitted by
#   `ipb vision-calibrate --image cal_X.png X` from three frames rendered with
#   `ipb render cal_X.png --motion still --x X` for X = -0.6, 0, 0.6 (seed 0, noise 2 DN):
# plane.homography fitted by ipb vision-calibrate from 6 points (cal_-0.6.png at x=-0.6, cal_0.0.png at x=0, cal_0.6.png at x=0.6); RMS residual 0.084 mm
camera:
  image_size:
  - 1280
  - 720
  fx: 528.26
  fy: 527.99
  cx: 645.525
  cy: 356.9645
  distortion:
    k1: -0.0421708
    k2: 0.0113528
    p1: 5.9933e-05
    p2: -0.000815951
    k3: -0.00532588
  fps: 60.0
  readout_time: 0.0
markers:
  hsv_low:
  - 100
  - 110
  - 50
  hsv_high:
  - 126
  - 255
  - 255
  min_area_px: 12
  max_area_px: 4000
  pendulum_length: 0.517
  length_tolerance: 0.15
tracking:
  roi_size: 100
plane:
  homography:
  - - 1.80077116095561
    - -0.03128395100814783
    - 0.09734466983853424
  - - -0.02844135861571262
    - -1.8071512274933714
    - 0.025831160185100007
  - - -0.026497666301662046
    - -0.05267037226194797
    - 1.0
  track_half_length: 0.905
  track_tolerance: 0.005
