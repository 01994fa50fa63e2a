# The thesis bench: "Design and Development of a Low-Cost Inverted Pendulum Test Bench"
# (capstone thesis, shared at shared/seed/inverted-pendulum-test-bench-thesis.txt).
# Every value cites where it comes from. SI units throughout.
name: thesis
gravity: 9.81                 # m/s^2, table 3.9
cart:
  mass: 0.7087                # kg, table 4.1 (0.637 cart + 0.023 shaft + 0.049 coupler, table 3.9)
  viscous_friction: 0.001     # N s/m, B1, table 3.8 (fine-tuned against the bench)
  fixed: false
pendulum:
  mass: 0.085                 # kg, table 3.9 (table 4.1: 0.08514)
  com_distance: 0.2585        # m, half of the 0.517 m rod, tables 3.9 / 4.1
  inertia_com: 0.005          # kg m^2 about the centre of mass, "system inertia", table 3.9
  viscous_friction: 0.0008    # N m s/rad, B2, table 3.8
actuator:
  type: dc_motor              # 12 V 150 RPM 70:1 37D gear motor, grey-box model 1
  torque_constant: 0.7007     # N m/A at the output shaft, Kt1, table 3.4
  back_emf_constant: 0.7007   # V s/rad at the output shaft, Kb, table 3.4
  resistance: 4.5562          # ohm, Ra, table 3.2 (La = 1.87 mH neglected: La/Ra = 0.41 ms)
  inertia: 0.011355           # kg m^2 at the output shaft, Jm1, table 3.4
  damping: 0.0074356          # N m s/rad at the output shaft, Dm1, table 3.4
  pulley_radius: 0.006        # m, section 4.3.3.1 eq. 4.2 ("outer diameter 12 mm"); NB a 16-tooth
                              # GT2 pulley (section 4.2.2) has a 5.09 mm pitch radius: the thesis is
                              # inconsistent here and we keep its stated value.
  voltage_limit: 12.0         # V, supply voltage, table 4.1
encoders:
  counts_per_rev: 10000       # 2500 PPR x4 quadrature, table 4.1 (SICK DBS36E-S3EK02500)
  cart_pulley_radius: 0.006   # m, free pulley, same 12 mm pulley as the drive (section 4.3.3.1)
track:
  length: 1.48                # m, effective length between the limit switches, table 4.1
  end_stop_margin: 0.02       # m, travel past a switch before the mechanical stop (assumed;
                              # table 4.1 gives 1.81 m total track including the end blocks)
effects: []                   # extra physics (see ipb_sim.effects); none in the nominal model
