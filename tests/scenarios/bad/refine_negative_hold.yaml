# expect: 8: refine: hold must not be negative
components:
  shaft: {fmu: Inertia, step_multiple: 2}
stop: 1 s
algorithm:
  refine:
    when: shaft.flange_a.w > 10 rpm
    hold: -0.1 s
