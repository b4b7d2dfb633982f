# expect: 6: refine: needs when:
components:
  shaft: {fmu: Inertia, step_multiple: 2}
stop: 1 s
algorithm:
  refine: {step_multiple: 1, hold: 1 s}
