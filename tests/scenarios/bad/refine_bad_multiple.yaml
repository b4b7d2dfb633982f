# expect: 8: refine: step_multiple must be a whole number >= 1, not 0
components:
  shaft: {fmu: Inertia, step_multiple: 2}
stop: 1 s
algorithm:
  refine:
    when: shaft.flange_a.w > 10 rpm
    step_multiple: 0
