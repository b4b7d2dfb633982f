# expect: 6: N.m
components:
  shaft: {fmu: Inertia, step_multiple: 2}
stop: 1 s
algorithm:
  refine: {when: shaft.flange_a.w > 10 N.m}
