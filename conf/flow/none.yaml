# Still water (the paper's): no flow is compiled into the step.
kind: none
params: {}
