# Single pendulum of the MultiArm-Pendulum bench, cart held fixed (free-swing recording).
# Source: Kaheman, Fasel, Bramburger, Strom, Kutz, Brunton, "The Experimental Multi-Arm Pendulum on
# a Cart: A Benchmark System for Chaos, Learning, and Control", arXiv 2205.06231 (2022), HardwareX 15
# (2023) e00465; data and parameters from github.com/dynamicslab/MultiArm-Pendulum (MIT licence),
# folder ParameterEstimation/SinglePendulum, copied to shared/data/real/multiarm-single-pendulum/.
# Pendulum values are the authors' fit, EstimatedParameters_SinglePendulum.mat = [a1, m1, I1, k1, g],
# of their viscous-only model  theta'' = -(k1 theta' - a1 g m1 sin theta) / (m1 a1^2 + I1)  with
# theta = 0 upright; in our convention (0 hanging) that is  J phi'' + m g l sin phi = -b phi',
# J = I_com + m l^2, i.e. exactly this rig's nominal model.  SI units throughout.
name: multiarm_single
gravity: 9.81001310127465       # m/s^2, g, fitted by the authors (EstimatedParameters[4])
cart:
  mass: 1.0                     # kg; not used: the cart is held fixed in this recording
  viscous_friction: 0.0         # N s/m; not used (cart fixed)
  fixed: true
pendulum:
  mass: 0.1475845717930773      # kg, m1 (EstimatedParameters[1])
  com_distance: 0.14775490106282646    # m, a1, pivot to centre of mass (EstimatedParameters[0])
  inertia_com: 0.00010911850520768577  # kg m^2, I1 about the centre of mass (EstimatedParameters[2])
  viscous_friction: 0.0002239401254935462  # N m s/rad, k1 (EstimatedParameters[3])
# No actuator: the recording is a free swing (the bench's HIWIN linear motor is not modelled).
encoders:
  # The recorded angle shows no quantisation: 54668 distinct values in 55001 samples, smallest
  # sample-to-sample change 8.76e-7 rad, so the resolution is at least 2 pi / 8.76e-7 = 7.17e6
  # counts/rev.  This is that lower bound measured from the data, not a datasheet value.
  counts_per_rev: 7170000
  cart_pulley_radius: 0.01      # m; not used (cart fixed, no cart encoder in this recording)
track:
  length: 1.0                   # m; not used (cart fixed)
effects: []                     # the authors' model has viscous friction only
