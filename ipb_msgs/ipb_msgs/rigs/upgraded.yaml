# The thesis bench with the motor `ipb feasibility --rig thesis --search` recommends:
# the same Pololu 37D 12 V motor family with the 6.25:1 gearbox (sold as "6.3:1", item 4747;
# datasheet "37D Metal Gearmotors", the thesis's reference [17]) instead of 70:1, on the same
# 12 V supply. The search (ipb_control/ipb_control/feasibility_search.py) walks 12, 18, 24 V and
# the family's real ratios (1, 6.25, 10, 18.75, 30, 50, 70, 102.08, 131.25, 150) from 70:1
# downwards, tunes the LQR weights per motor and simulates the KPI cases 1, 3, 5, 10, 15 deg.
# No motor of the family can meet the 15 deg case on <= 24 V: the least cart travel ANY
# controller needs from 15 deg (ipb_control/ipb_control/feasibility_bound.py, linear model) is
# 0.226 m for this motor at 24 V and >= 0.205 m for any gear ratio or pulley of it at 24 V,
# against the 0.20 m target. 6.25:1 at 12 V is the first meeting 1, 3, 5 and 10 deg, with the
# LQR weights Q = diag(100, 2500, 0, 0), R = 1/144 (Bryson x_max = 0.1 m, theta_max = 0.02 rad);
# the lqr law uses the gentlest grid set that also meets 1-10 deg, Q = diag(25, 400, 0, 0)
# (x_max = 0.2 m, theta_max = 0.05 rad), because the search's pick kept oscillating through the
# serial link (ipb_control.laws.lqr.PRESET_WEIGHTS).
# Everything except the actuator is the thesis rig (see thesis.yaml).
# Motor scaling through an ideal gearbox of ratio N from the identified 70:1 values
# (thesis table 3.4): Kt, Kb ~ N; Jm, Dm ~ N^2; R unchanged (same winding).
# N / 70 = 6.25 / 70 = 0.0892857. Gearbox efficiency and gearbox inertia are neglected; the
# model's no-load speed is 1713 rpm at the output shaft (datasheet: 1600 rpm at 12 V).
name: upgraded
gravity: 9.81                 # m/s^2, table 3.9
cart:
  mass: 0.7087                # kg, table 4.1
  viscous_friction: 0.001     # N s/m, B1, table 3.8
  fixed: false
pendulum:
  mass: 0.085                 # kg, table 3.9
  com_distance: 0.2585        # m, half of the 0.517 m rod, tables 3.9 / 4.1
  inertia_com: 0.005          # kg m^2, "system inertia", table 3.9
  viscous_friction: 0.0008    # N m s/rad, B2, table 3.8
actuator:
  type: dc_motor              # Pololu 37D 12 V, 6.25:1 gearbox (same motor, other gear ratio)
  torque_constant: 0.0625625  # N m/A at the output shaft: 0.7007 (Kt1, table 3.4) x 6.25/70
  back_emf_constant: 0.0625625 # V s/rad at the output shaft: 0.7007 (Kb, table 3.4) x 6.25/70
  resistance: 4.5562          # ohm, Ra, table 3.2 (same winding)
  inertia: 9.05214e-05        # kg m^2 at the output shaft: 0.011355 (Jm1, table 3.4) x (6.25/70)^2
  damping: 5.92761e-05        # N m s/rad at the output shaft: 7.4356e-3 (Dm1, table 3.4) x (6.25/70)^2
  pulley_radius: 0.006        # m, section 4.3.3.1 eq. 4.2 (as the thesis rig)
  voltage_limit: 12.0         # V, the thesis's 12 V supply (table 4.1); the search tried 12 V first
encoders:
  counts_per_rev: 10000       # 2500 PPR x4 quadrature, table 4.1
  cart_pulley_radius: 0.006   # m, free pulley, section 4.3.3.1
track:
  length: 1.48                # m, between the limit switches, table 4.1
  end_stop_margin: 0.02       # m, as thesis.yaml (assumed)
effects: []                   # extra physics (see ipb_sim.effects); none in the nominal model
