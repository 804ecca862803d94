# A run that would take minutes, stopped by --timeout: failed, exit 1.
# args: run {file} --engine kinematic --no-record --quiet --out {out} --timeout 1
# exit: 1
# expect: timed out: wall-time limit of 1 s
name: wall-time
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
lbcs: {gains: {convergence: [1.0e6, 1.0e6]}}
simulation: {duration: 100}
