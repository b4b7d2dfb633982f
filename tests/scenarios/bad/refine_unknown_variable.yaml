# expect: 6: 'shaft' (Inertia) has no variable 'flange_a.v'
components:
  shaft: {fmu: Inertia, step_multiple: 2}
stop: 1 s
algorithm:
  refine: {when: shaft.flange_a.v > 10 rad/s}
