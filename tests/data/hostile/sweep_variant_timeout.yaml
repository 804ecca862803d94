# A stiff variant in a sweep stopped by --timeout or by limits.integrator_steps, whichever
# comes first on the machine: recorded as a timeout or an error, the study goes on (the
# other variant runs its 4 s and fails its criteria: it does not arrive in time).
# args: sweep {file} --vary lbcs.gains.convergence[0]=15,1e6 --out {out} --jobs 1 --quiet --timeout 4
# exit: 0
# expect: 2 variants (2 run now): passed 0, failed 1, violated 0, error
# expect: invalid 0; pass rate 0/2
name: stiff-sweep
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
simulation: {duration: 4, engines: [kinematic]}
