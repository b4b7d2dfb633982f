# expect: 6: refine: no component has step_multiple > 1
components:
  shaft: {fmu: Inertia}
stop: 1 s
algorithm:
  refine: {when: shaft.flange_a.w > 10 rad/s}
