# The thesis bench with the motor `ipb feasibility --rig thesis --search` recommends:
# the same Pololu 37D 12 V motor family at 4.4:1 instead of 70:1, on the same 12 V supply.
# The search (ipb_control/ipb_control/feasibility.py) walks 12, 18, 24 V and the 37D gear
# ratios from 70:1 downwards, designs the default LQR (Bryson weights) for each candidate and
# simulates the KPI cases 1, 3, 5, 10, 15 deg; no candidate meets all five (at 15 deg every
# one needs > 0.2 m of cart travel, best 0.26 m), and 4.4:1 at 12 V is the first meeting the
# most (1-10 deg). Everything except the actuator is the thesis rig (see thesis.yaml).
# Motor scaling through an ideal gearbox of ratio N from the identified 70:1 values
# (thesis table 3.4): Kt, Kb ~ N; Jm, Dm ~ N^2; R unchanged (same winding).
# N / 70 = 4.4 / 70 = 0.0628571. Gearbox efficiency and gearbox inertia are neglected.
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
  type: dc_motor              # Pololu 37D 12 V, 4.4:1 gearbox (same motor, other gear ratio)
  torque_constant: 0.044044   # N m/A at the output shaft: 0.7007 (Kt1, table 3.4) x 4.4/70
  back_emf_constant: 0.044044 # V s/rad at the output shaft: 0.7007 (Kb, table 3.4) x 4.4/70
  resistance: 4.5562          # ohm, Ra, table 3.2 (same winding)
  inertia: 4.48638e-05        # kg m^2 at the output shaft: 0.011355 (Jm1, table 3.4) x (4.4/70)^2
  damping: 2.93782e-05        # N m s/rad at the output shaft: 7.4356e-3 (Dm1, table 3.4) x (4.4/70)^2
  pulley_radius: 0.006        # m, section 4.3.3.1 eq. 4.2 (as the thesis rig)
  voltage_limit: 12.0         # V, the thesis's 12 V supply (table 4.1); the search tried 12 V first
encoders:
  counts_per_rev: 10000       # 2500 PPR x4 quadrature, table 4.1
  cart_pulley_radius: 0.006   # m, free pulley, section 4.3.3.1
track:
  length: 1.48                # m, between the limit switches, table 4.1
  end_stop_margin: 0.02       # m, as thesis.yaml (assumed)
effects: []                   # extra physics (see ipb_sim.effects); none in the nominal model
