description: >
  The WLTC class 3b of scenarios/wltc.yaml with a coupling chosen for speed at the accuracy the cycles
  ask for (fuel within 0.1 %, speed within 0.5 % of the peak against the monolithic reference): the
  driver at 20 ms, the drive line (engine, converter, gearbox, differential, car) at 40 ms, and at 20 ms
  while the gearbox's schedule is near a shift line or shifting (algorithm: refine, when
  gearbox.shift_margin < 0.4 m/s: a shift decision that the 40 ms exchange would move by a few
  hundredths of a m/s comes at the time the 20 ms one puts it). benchmarks/cycle_coupling_choice.py
  and docs/performance.md give its error and speed against the shipped coupling. Run: ptcosim run
  scenarios/wltc_fast.yaml
extends: wltc.yaml
components:
  engine: {step_multiple: 2, parameters: {integrator_step: 40 ms}}
  converter: {step_multiple: 2, parameters: {integrator_step: 40 ms}}
  gearbox: {step_multiple: 2, parameters: {integrator_step: 40 ms}}
  diff: {step_multiple: 2, parameters: {integrator_step: 40 ms}}
  car: {step_multiple: 2, parameters: {integrator_step: 40 ms}}
algorithm:
  step: 20 ms
  refine: {when: gearbox.shift_margin < 0.4 m/s, step_multiple: 1}
