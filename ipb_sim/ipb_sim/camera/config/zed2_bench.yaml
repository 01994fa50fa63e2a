# Synthetic camera of the ipb bench: ZED 2 left image at 1280x720 (thesis section 6.3.2
# intrinsics) looking at the thesis bench from about 1.8 m (thesis section 4.4).
# Bench frame: origin at the track centre at pivot height, X right along the track as seen
# from the camera, Y up, Z towards the camera [m].
camera:
  image_size: [1280, 720]
  fx: 528.26
  fy: 527.99
  cx: 645.525
  cy: 356.9645
  distortion: {k1: -0.0421708, k2: 0.0113528, p1: 5.9933e-5, p2: -0.000815951, k3: -0.00532588}
pose:
  position: [0.05, 0.12, 1.8]   # camera centre in the bench frame [m]
  yaw_deg: 1.5                  # small misalignment: the real camera is set up by hand
  pitch_deg: 3.0
  roll_deg: 0.8
scene:
  pendulum_plane_z: 0.0         # plane of the rod and both markers [m]
  pendulum_length: 0.517        # pivot to bob centre [m], thesis table 4.1
  track_length: 1.81            # thesis table 4.1 (total length)
  track_z: -0.04                # rails behind the pendulum plane [m]
  cart_width: 0.16
  cart_height: 0.09
  rod_width: 0.012
  coupler_marker_radius: 0.02   # blue painted coupler at the pivot [m]
  bob_marker_radius: 0.025      # blue painted bob [m]
