description: >
  Scenario 9a: the EPA Urban Dynamometer Driving Schedule (UDDS, FTP-72: 1369 s, 11.99 km,
  max 91.2 km/h) driven by the speed-tracking Driver on the whole powertrain of scenario 1
  (mean-value engine, Kotwicki converter, 4-speed automatic in D, open differential, the
  mid-size FWD car). The driver reads the cycle speed (scenarios/cycles/udds.csv, 1 Hz,
  linear between the points) and the car's speed; its accelerator drives the engine's
  throttle and the gearbox's shift schedule, its brake the car's brake pedal. Road load:
  the EPA coastdown coefficients of the car (road_load_model 2), which are also the
  driver's feed-forward (A, B, C below); the driver's mass is the car's equivalent mass
  (m + 4 J_w/r^2 + the driveline reflected in 2nd gear, ~1700 kg) and its full-brake
  force the car's brake capacity (6000 N.m / 0.326 m). Gears: the transmission's own
  throttle-dependent schedule (upshifts at 20/35/55 km/h with the throttle closed, 55/95/
  140 km/h at full throttle). The converter's lock-up clutch follows the gearbox's lock-up
  schedule (gearbox.lockup: 3rd above 60 km/h, 4th above 70 km/h, released below 52/62
  km/h, above 60 deg of throttle and during shifts); its elastic element is the lock-up
  clutch's torsional damper, 1500 N.m/rad and 10 N.m.s/rad (26 N.m/deg; the converter's
  5000 N.m/rad default is a stiff clutch). Communication: base step 10 ms, the driver's pedal
  update (against the monolithic reference, which evaluates the driver continuously, 10 ms
  leaves 0.042 m/s = 0.29 % of speed error over the first 120 s, 20 ms 0.076 m/s = 0.52 %,
  mostly at the launch: the hold brake's release time). The drive line (engine, converter,
  gearbox, differential, car) steps every 20 ms (step_multiple 2) with shadow-inertia
  coupling (algorithm: shadow_inertias, components/shadow.py): the converter and the
  differential integrate copies of the engine's and the gearbox's inertias over each step
  and hand them the step-mean torques, so the lock-up damper and the drive shaft, stiff
  against those inertias, need no 2 ms step (the explicit coupling's limit: 3 ms already
  created energy at the drive shaft in 4th gear). Over the full WLTC this takes the fuel to
  within 0.003 % of the monolithic reference at a quarter of the wall time of the 2 ms explicit
  coupling (52-56 s against 228 s in one week's measurements; docs/performance.md). Each FMU's integrator_step is 20 ms: a bound;
  the engine, the converter and the gearbox sub-step by their own stiffness (the delay stages,
  the lock-up clutch's plastic flow and damper, a slipping shift clutch), the differential
  and the car take one ROS2 step. The price is the driveline's shuffle (~6 Hz in 2nd gear):
  on its linear model 20 ms puts its frequency 28 % low (benchmarks/coupling_schemes.py), which
  the cycles' speed trace, fuel and energy books do not see (against the reference: docs/
  reference.md); driveability (tip_in_tip_out.yaml) runs at 1 ms. The driver's look-ahead
  input is not used: reading the cycle ahead (lead: 0.5 or 1 s) made the trace error
  worse with this feed-forward (docs/powertrain_scenarios.md). Run: ptcosim run
  scenarios/udds.yaml --plot
components:
  engine: {fmu: MeanValueEngine, step_multiple: 2, parameters: {integrator_step: 20 ms}}
  converter:
    fmu: TorqueConverter
    step_multiple: 2
    parameters: {lockup_stiffness: 1500 N.m/rad, lockup_damping: 10 N.m.s/rad, integrator_step: 20 ms}
  gearbox: {fmu: AutomaticTransmission, step_multiple: 2, parameters: {integrator_step: 20 ms}}
  diff: {fmu: BevelDifferential, step_multiple: 2, parameters: {integrator_step: 20 ms}}
  car: {fmu: Vehicle, step_multiple: 2, parameters: {road_load_model: 2, integrator_step: 20 ms}}
  driver:
    fmu: Driver
    parameters: {mass: 1700 kg, road_load_A: 158.13 N, road_load_B: 2.1483, road_load_C: 0.40510,
                 F_drive_max: 6000 N, F_brake_max: 18405 N, k_p: 1.0, k_i: 0.1, t_filter: 0.5 s,
                 v_standstill: 0.1 m/s, hold_brake: 0.3}
connections:
  - engine.crankshaft -> converter.pump
  - converter.turbine -> gearbox.input
  - gearbox.output -> diff.input
  - diff.left -> car.wheel_FL
  - diff.right -> car.wheel_FR
  - gearbox.lockup -> converter.lockup
  - driver.throttle -> engine.throttle
  - driver.throttle -> gearbox.throttle
  - driver.brake -> car.brake_pedal
  - car.speed -> driver.vehicle_speed
signals:
  driver.target_speed: {csv: cycles/udds.csv, time: cycSecs, value: cycMps, unit: m/s}
stop: 1369 s
algorithm: {method: gauss-seidel, step: 10 ms, extrapolation: 0, shadow_inertias: true}
output:
  interval: 100 ms
  variables: [car.speed, car.distance, driver.target_speed, driver.speed_error, driver.throttle, driver.brake,
              engine.speed_rpm, engine.fuel_mass_used, gearbox.gear, gearbox.lockup, converter.speed_ratio,
              car.energy_drag, car.energy_roll, car.energy_brake, car.energy_slip]
  plot: [[car.speed, driver.target_speed], [driver.speed_error], [driver.throttle, driver.brake], [gearbox.gear, gearbox.lockup],
         [engine.speed_rpm], [engine.fuel_mass_used]]
cycle:
  # fuel, CO2 and SAE J2951 ratings after the run (docs/scenarios.md, "cycle"); the UDDS's two bags of the FTP
  phases:
    - {name: bag 1, start: 0 s, end: 505 s}
    - {name: bag 2, start: 505 s, end: 1369 s}
  test_mass: 1644.27 kg   # J2951's ETW: the car's test mass (car.m); the road load is the driver's (EPA coastdown)
