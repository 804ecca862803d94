# Convergence gains of 10^9 make the system stiff: steps of ns; the step count bound ends it.
# args: run {file} --engine kinematic --no-record --quiet --out {out}
# exit: 1
# expect: 300 integrator steps tried
# expect: limits.integrator_steps
name: stiff
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
lbcs: {gains: {convergence: [1.0e9, 1.0e9]}}
simulation: {duration: 4}
limits: {integrator_steps: 300}
